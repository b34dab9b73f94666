"""What an MJCF's <option> writes is the plant's (timestep, integrator) unless the caller asks for
another, and then a warning names the file, the field, the MJCF's value and the one used; where the
MJCF writes none, the project's defaults (RK4, 1 ms). Both backends (conftest)."""
import re
import warnings

import mujoco
import pytest

from urvm_mj import Plant
from urvm_mj.model import URVM
from urvm_mj.plant.mjcf_options import DEFAULTS, MJCFOptionOverridden
from urvm_mj.plant.model_io import default_mjcf, load_spec
from urvm_mj.resources import mjcf_path, shipped_mjcf

RK4, EULER = mujoco.mjtIntegrator.mjINT_RK4, mujoco.mjtIntegrator.mjINT_EULER
OPTION = re.compile(r"<option\b[^>]*>")


def _with_option(attributes):
    """The shipped urvm.xml with its <option ...> start tag's attributes replaced (a string)."""
    text = default_mjcf().read_text()
    return OPTION.sub(f'<option {attributes} gravity="0 0 9.81" density="0" viscosity="0">', text, count=1)


def _quiet(fn):
    with warnings.catch_warnings():
        warnings.simplefilter("error", MJCFOptionOverridden)
        return fn()


def test_the_plant_takes_the_timestep_and_integrator_its_mjcf_writes():
    p = _quiet(lambda: Plant(_with_option('timestep="0.0025" integrator="Euler"')))
    assert p.timestep == 0.0025 and p.model.opt.integrator == EULER and p.integrator == "euler"


def test_an_mjcf_that_writes_mujocos_own_defaults_keeps_them():
    """0.002 s and Euler are MuJoCo's defaults: written, they are still the MJCF's (read from the XML)."""
    p = _quiet(lambda: Plant(_with_option('timestep="0.002" integrator="Euler"')))
    assert p.timestep == 0.002 and p.integrator == "euler"


def test_an_mjcf_that_writes_no_option_gets_rk4_and_1_ms():
    p = _quiet(lambda: Plant(_with_option("")))
    assert (p.integrator, p.timestep) == (DEFAULTS["integrator"], DEFAULTS["timestep"]) == ("rk4", 0.001)
    assert p.model.opt.integrator == RK4


def test_an_explicit_value_other_than_the_mjcfs_is_used_and_said_naming_file_field_and_values(tmp_path):
    f = tmp_path / "mine.xml"
    f.write_text(_with_option('timestep="0.0025" integrator="Euler"'))
    with pytest.warns(MJCFOptionOverridden) as got:
        p = Plant(f, integrator="rk4", timestep=0.001)
    assert (p.integrator, p.timestep) == ("rk4", 0.001)
    texts = sorted(str(w.message) for w in got)
    assert len(texts) == 2, texts
    assert str(f) in texts[0] and "<option integrator>" in texts[0] and '"Euler"' in texts[0] \
        and "integrator='rk4'" in texts[0]
    assert str(f) in texts[1] and "<option timestep>" in texts[1] and "0.0025 s" in texts[1] \
        and "timestep=0.001 s" in texts[1]
    assert all(w.filename == __file__ for w in got)      # pointing at the caller's line


def test_an_explicit_value_equal_to_the_mjcfs_is_silent():
    p = _quiet(lambda: Plant(_with_option('timestep="0.0025" integrator="Euler"'), integrator="euler",
                             timestep=0.0025))
    assert (p.integrator, p.timestep) == ("euler", 0.0025)


@pytest.mark.parametrize("name", shipped_mjcf())
def test_every_shipped_mjcf_writes_rk4_and_1_ms_so_the_package_callers_stay_silent(name):
    """The package's callers (env tasks, Scenario, experiments, pool-replay) pass rk4 / 1 ms: the
    shipped models write exactly that, so nothing is said and every result is what it was."""
    written = load_spec(mjcf_path(name))[0].option     # the plugin registered first (urvm-native.xml)
    assert (written.timestep, written.integrator) == (0.001, RK4)
    p = _quiet(lambda: Plant(mjcf_path(name), integrator="rk4", timestep=0.001))
    q = _quiet(lambda: Plant(mjcf_path(name)))
    assert (p.timestep, p.integrator) == (q.timestep, q.integrator) == (0.001, "rk4")


def test_an_option_written_in_an_included_file_is_the_mjcfs(tmp_path):
    (tmp_path / "inner.xml").write_text(_with_option('timestep="0.002" integrator="Euler"'))
    (tmp_path / "outer.xml").write_text('<mujoco model="outer"><include file="inner.xml"/></mujoco>')
    p = _quiet(lambda: Plant(tmp_path / "outer.xml"))
    assert (p.timestep, p.integrator) == (0.002, "euler")


def test_a_described_urvm_written_to_mjcf_writes_its_option():
    xml = URVM.thesis().to_mjcf()
    assert re.search(r'<option [^>]*timestep="0.001" integrator="RK4"', xml)
    p = _quiet(lambda: Plant(xml, integrator="rk4", timestep=0.001))
    assert (p.timestep, p.integrator) == (0.001, "rk4")


def test_an_mjcf_integrator_the_plant_cannot_step_with_is_refused_naming_the_file(tmp_path):
    f = tmp_path / "implicit.xml"
    f.write_text(_with_option('integrator="implicit"'))
    with pytest.raises(ValueError, match=rf'{re.escape(str(f))}: its <option integrator="implicit">.*'
                                         r'pass integrator='):
        Plant(f)
    with pytest.warns(MJCFOptionOverridden, match=r'integrator> is "implicit"; the Plant uses '
                                                  r"integrator='implicitfast'"):
        p = Plant(f, integrator="implicitfast")      # the caller chooses: used, and said
    assert p.integrator == "implicitfast"


def test_an_mjcf_timestep_beyond_the_plants_longest_is_refused_naming_the_file(tmp_path):
    f = tmp_path / "slow.xml"
    f.write_text(_with_option('timestep="5"'))
    with pytest.raises(ValueError, match=rf"{re.escape(str(f))}: its <option timestep> \(s\) must be <= 1"):
        Plant(f)


def test_an_mjcf_that_enables_autoreset_is_told_the_plant_disables_it():
    xml = _with_option('timestep="0.001"').replace('<flag contact="disable"/>',
                                                   '<flag contact="disable" autoreset="enable"/>')
    with pytest.warns(MJCFOptionOverridden, match=r"MJCF string: the MJCF's <option flag autoreset> is "
                                                  r'"enable"; the Plant uses autoreset disabled'):
        p = Plant(xml)
    assert p.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET


def test_an_mjspec_counts_a_value_other_than_mujocos_default_as_written():
    spec = mujoco.MjSpec.from_string(_with_option(""))
    spec.option.timestep = 0.004
    p = _quiet(lambda: Plant(spec))
    assert (p.timestep, p.integrator) == (0.004, "rk4")      # the integrator: MuJoCo's default, unwritten
