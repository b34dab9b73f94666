"""Sensors on the Measurement (control/sensors.py) and their C port (native/src/urvm_sensors.c)."""
import copy
import math
import pickle

import numpy as np
import pytest
from native_build import require_native

from urvm_mj import Plant
from urvm_mj.control import Measurement, StationKeeper
from urvm_mj.control import sensors as sn
from urvm_mj.control.sensors import CHANNELS, Channel, NativeSensors, SensedKeeper, Sensors
from urvm_mj.model import URVM

N, H = 3, 4            # the thesis URVM
SIZE = 12 + 2 * N + H


def truths(count, seed=1):
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, 3.0, (count, SIZE))


def test_default_is_the_perfect_measurement_bit_for_bit():
    x = truths(1)[0]
    x[[0, 7, 20]] = -0.0                     # a zero step must keep even the sign of zero
    zeros = Sensors(N, H, position=Channel(), joint_rates={"sigma": 0.0, "bias": [0, 0, 0]})
    for s in (Sensors(N, H), zeros):
        assert s.perfect
        for t in (0.0, 0.1):
            y = s.apply(t, x)
            assert y.tobytes() == x.tobytes() and y is not x
    s = Sensors(N, H, position={"sigma": 0.01})    # only the noisy channel moves, the rest keeps its bits
    y = s.apply(0.0, x)
    assert y[3:].tobytes() == x[3:].tobytes() and not np.array_equal(y[:3], x[:3])


def test_seeded_noise_is_reproducible_and_reset_replays():
    xs = truths(50)
    kw = dict(position={"sigma": 0.1}, angular_velocity={"sigma": [0.01, 0.02, 0.03], "rate": 50.0},
              propeller_rates={"sigma": 1.0, "latency": 2})
    a, b, c = Sensors(N, H, seed=7, **kw), Sensors(N, H, seed=7, **kw), Sensors(N, H, seed=8, **kw)
    ya = [a.apply(0.001 * i, x) for i, x in enumerate(xs)]
    yb = [b.apply(0.001 * i, x) for i, x in enumerate(xs)]
    yc = [c.apply(0.001 * i, x) for i, x in enumerate(xs)]
    assert all(p.tobytes() == q.tobytes() for p, q in zip(ya, yb))
    assert not np.array_equal(ya[0][:3], yc[0][:3])
    a.reset()
    assert all(a.apply(0.001 * i, x).tobytes() == p.tobytes() for i, (x, p) in enumerate(zip(xs, ya)))


def test_noise_statistics_match_sigma_to_two_percent():
    # 10^5 samples of one component through apply (the sampled path), and 10^5 draws of another stream
    sigma = 0.25
    s = Sensors(N, H, seed=3, linear_velocity={"sigma": [sigma, 0.0, 0.0]})
    x = np.zeros(SIZE)
    e = np.array([s.apply(1e-3 * i, x)[6] for i in range(100_000)])
    assert abs(np.std(e) / sigma - 1.0) < 0.02
    assert abs(np.mean(e)) < 4 * sigma / math.sqrt(e.size)          # 4 standard errors
    z = np.array([sn.normal(sn.stream_key(11, 2, 1), k) for k in range(100_000)])
    assert abs(np.std(z) - 1.0) < 0.02 and abs(np.mean(z)) < 4 / math.sqrt(z.size)
    # Gaussian shape: the fraction beyond 2 sigma is 4.55 % (erfc(sqrt(2)))
    assert abs(np.mean(np.abs(z) > 2.0) - math.erfc(math.sqrt(2.0))) < 0.003
    assert abs(np.corrcoef(e[:-1], e[1:])[0, 1]) < 0.02               # white: no lag-1 correlation


def test_bias_and_quantisation_are_exact():
    x = truths(1, seed=5)[0]
    s = Sensors(N, H, joint_positions={"bias": [0.1, -0.2, 0.0], "quantum": 0.01})
    y = s.apply(0.0, x)
    b = np.array([0.1, -0.2, 0.0])
    want = np.floor((x[12:15] + b) / 0.01 + 0.5) * 0.01
    assert np.array_equal(y[12:15], want)
    assert np.all(np.abs(y[12:15] - (x[12:15] + b)) <= 0.005 + 1e-15)


def test_sample_rate_holds_between_samples():
    # a 10 Hz DVL read at 1 kHz controller updates: new values at t = 0, 0.1, 0.2, ... only
    s = Sensors(N, H, seed=2, linear_velocity={"sigma": 0.05, "rate": 10.0})
    xs = truths(501, seed=9)
    ts = 1e-3 * np.arange(501)
    ys = np.array([s.apply(t, x)[6:9] for t, x in zip(ts, xs)])
    changed = np.nonzero(np.any(np.diff(ys, axis=0) != 0.0, axis=1))[0] + 1
    assert ts[changed].tolist() == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5], abs=1e-12)
    for i in (0, 100, 200):   # a held value is the sample taken then: truth at that update plus its noise
        assert np.all(np.abs(ys[i] - xs[i, 6:9]) < 0.05 * 6)
        assert np.array_equal(ys[i + 50], ys[i])


def test_latency_delays_by_whole_control_updates():
    kw = dict(attitude={"sigma": 0.01}, joint_rates={"bias": 0.5})
    now, late = Sensors(N, H, seed=4, **kw), Sensors(N, H, seed=4, attitude={"sigma": 0.01, "latency": 3},
                                                    joint_rates={"bias": 0.5, "latency": 3})
    xs = truths(20, seed=6)
    y0 = [now.apply(0.01 * i, x) for i, x in enumerate(xs)]
    y3 = [late.apply(0.01 * i, x) for i, x in enumerate(xs)]
    for i in range(20):
        j = max(i - 3, 0)     # the first reading until three updates have passed
        assert np.array_equal(y3[i][3:6], y0[j][3:6]) and np.array_equal(y3[i][15:18], y0[j][15:18])
        assert np.array_equal(y3[i][:3], xs[i][:3])     # the other channels are not delayed


def test_bad_configuration_and_input_are_named():
    with pytest.raises(ValueError, match="unknown channel.*'gps'"):
        Sensors(N, H, gps={"sigma": 1.0})
    with pytest.raises(ValueError, match=r"position.sigma.*>= 0"):
        Sensors(N, H, position={"sigma": -1.0})
    with pytest.raises(ValueError, match=r"joint_rates.bias: need a number or 3 numbers"):
        Sensors(N, H, joint_rates={"bias": [1.0, 2.0]})
    with pytest.raises(ValueError, match=r"attitude.rate"):
        Sensors(N, H, attitude={"rate": 0.0})
    with pytest.raises(ValueError, match=r"attitude.latency"):
        Sensors(N, H, attitude={"latency": 1.5})
    with pytest.raises(ValueError, match="unknown field.*'noise'"):
        Sensors(N, H, attitude={"noise": 1.0})
    with pytest.raises(ValueError, match="seed"):
        Sensors(N, H, seed=-1)
    s = Sensors(N, H, position={"sigma": 0.1})
    with pytest.raises(ValueError, match="22 numbers, got shape"):
        s.apply(0.0, np.zeros(21))
    s.apply(1.0, np.zeros(SIZE))
    with pytest.raises(ValueError, match="time went backwards"):
        s.apply(0.5, np.zeros(SIZE))
    with pytest.raises(ValueError, match="not finite"):
        s.apply(float("nan"), np.zeros(SIZE))


@pytest.mark.parametrize("field, value", [
    ("sigma", 1j), ("sigma", {}), ("sigma", object()), ("sigma", [0.1, "a", 0.2]), ("sigma", True),
    ("bias", 10 ** 400), ("bias", [None, 1.0, 2.0]), ("quantum", [[0.1, 0.1, 0.1]]), ("quantum", "0.1"),
    ("rate", 5e-324), ("rate", 10 ** 400), ("rate", 1j), ("rate", "5"), ("rate", float("nan")),
], ids=lambda v: repr(v)[:12])
def test_a_field_that_is_not_usable_real_numbers_is_refused_naming_channel_and_field(field, value):
    """Complex, strings, objects, bools, ints beyond float range, a rate whose period 1 / rate is
    infinite: a ValueError naming the channel and field (not numpy's TypeError or OverflowError, not
    a C twin that refuses its packed buffer)."""
    with pytest.raises(ValueError, match=rf"^Sensors: attitude\.{field}: need "):
        Sensors(N, H, attitude={field: value})


def test_quantising_or_holding_beyond_float_range_gives_inf_in_python_as_in_c():
    """y / quantum and (t - t0) / period may overflow: the Python floor keeps inf as C's floor does (no
    OverflowError), bit for bit with the C port, and a sample rate so high that the sample index
    overflows holds from then on in both."""
    require_native()
    py = Sensors(N, H, position={"quantum": 5e-324}, joint_rates={"quantum": 1e-310},
                 attitude={"rate": 1e308, "sigma": 0.1})
    c = NativeSensors(py)
    for i, x in enumerate(truths(5)):
        a, b = py.apply(2.0 * i, x), c.apply(2.0 * i, x)
        assert a.tobytes() == b.tobytes(), i
    assert np.isinf(a[:3]).all() and np.isinf(a[12 + N:12 + 2 * N]).all()
    assert a[3:6].tobytes() == py.apply(1e3, x)[3:6].tobytes()      # k = inf: held


def test_the_python_and_c_twins_hand_a_run_over_bit_for_bit():
    """A Sensors sampled in turns by Python (``apply``) and by its C twin (as the compiled loop does),
    and copied or pickled between turns, gives the bits of one sampled in Python throughout: the
    noise counters, holds and latency queues pass from one twin to the other."""
    require_native()
    kw = dict(position={"sigma": 0.1, "rate": 300.0}, attitude={"quantum": 1e-3, "latency": 2},
              joint_rates={"sigma": 0.01, "bias": 0.5, "latency": 3, "rate": 150.0},
              propeller_rates={"sigma": 1.0, "latency": 1})
    ref, s = Sensors(N, H, seed=7, **kw), Sensors(N, H, seed=7, **kw)
    turns = [("python", 3), ("c", 5), ("python", 1), ("copy", 0), ("c", 4), ("pickle", 0), ("python", 2),
             ("c", 1)]
    i, xs = 0, truths(20, seed=4)
    for who, count in turns:
        if who in ("copy", "pickle"):
            s = copy.deepcopy(s) if who == "copy" else pickle.loads(pickle.dumps(s))
        for _ in range(count):
            t, x = 0.001 * i, xs[i]
            want = ref.apply(t, x)
            if who == "python":
                got = s.apply(t, x)
            else:
                assert s.compiled is not None
                got = s._native.apply(t, x)
            assert got.tobytes() == want.tobytes(), (who, i)
            i += 1


def test_the_c_twin_reports_its_last_update_time():
    require_native()
    py = Sensors(N, H, position={"sigma": 0.1})
    c = NativeSensors(py)
    assert c.last_time() is None
    c.apply(0.25, np.zeros(SIZE))
    assert c.last_time() == 0.25
    c.reset()
    assert c.last_time() is None


def test_measure_keeps_tau_and_current_and_sizes_from_the_description():
    s = Sensors.for_description(URVM.thesis(), position={"bias": 1.0})
    assert (s.n_joints, s.n_thrusters) == (N, H)
    m = Measurement(t=0.0, eta=np.zeros(6), nu=np.zeros(6), q=np.zeros(3), qd=np.zeros(3), tau=[1.0, 2, 3],
                    omega=np.zeros(4), current=(np.ones(3), np.zeros(3)))
    r = s.measure(m)
    assert np.array_equal(r.eta, [1, 1, 1, 0, 0, 0]) and np.array_equal(r.tau, [1, 2, 3])
    assert np.array_equal(r.current[0], np.ones(3))


def _random_config(rng, seed):
    kw = {}
    for name in CHANNELS:
        if rng.random() < 0.3:
            continue
        size = {"joint_positions": N, "joint_rates": N, "propeller_rates": H}.get(name, 3)
        kw[name] = Channel(sigma=rng.uniform(0, 0.2, size) * (rng.random() < 0.8),
                           bias=rng.normal(0, 0.1, size) * (rng.random() < 0.5),
                           quantum=(10.0 ** rng.uniform(-4, -1)) * (rng.random() < 0.4),
                           rate=None if rng.random() < 0.5 else float(rng.choice([5.0, 10.0, 100.0, 333.0])),
                           latency=int(rng.integers(0, 4)))
    return Sensors(N, H, seed=seed, **kw)


def test_c_port_equals_python_bit_for_bit():
    require_native()
    rng = np.random.default_rng(12)
    for trial in range(12):
        seed = int(rng.integers(0, 2 ** 63)) * 2 + trial % 2          # seeds over the whole 64 bits
        py = _random_config(rng, seed)
        c = NativeSensors(py)
        period = float(rng.choice([0.001, 0.002, 0.01]))
        xs = truths(300, seed=trial)
        for rep in range(2):           # and after a reset
            for i, x in enumerate(xs):
                t = period * i
                a, b = py.apply(t, x), c.apply(t, x)
                assert a.tobytes() == b.tobytes(), (trial, rep, i, py, a - b)
            py.reset(); c.reset()
    c = NativeSensors(Sensors(N, H))
    with pytest.raises(ValueError, match="wrong truth size"):
        c.apply(0.0, np.zeros(SIZE + 1))
    c.apply(1.0, np.zeros(SIZE))
    with pytest.raises(ValueError, match="backwards"):
        c.apply(0.0, np.zeros(SIZE))


def _keeper(backend, period):
    desc = URVM.thesis().estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)
    return StationKeeper(desc, period=period, layout=URVM.thesis(), backend=backend)


@pytest.mark.parametrize("backend", ["python", "native"])
def test_due_says_when_the_keeper_recomputes(backend):
    if backend == "native":
        require_native()
    kp = _keeper(backend, 0.005)
    p = Plant()
    p.set_state(nu=[0.05, 0.0, 0.0, 0.0, 0.0, 0.02])
    updates = []
    for k in range(40):
        m = Measurement.from_plant(p, tau=[0.5, 0.0, 0.0])
        due, before = kp.due(m.t), kp.last
        v = kp(m)
        updates.append(kp.last is not before)
        assert due == updates[-1], (k, m.t)
        p.step(voltage=v, tau=[0.5, 0.0, 0.0])
    assert sum(updates) == 8              # 40 ms at 5 ms


@pytest.mark.parametrize("backend", ["python", "native"])
def test_sensed_keeper_samples_only_at_updates(backend):
    if backend == "native":
        require_native()

    class Counting(Sensors):
        calls = 0

        def apply(self, t, truth):
            Counting.calls += 1
            return super().apply(t, truth)

    def run(sensors):
        kp = _keeper(backend, 0.004)
        ctl = kp if sensors is None else SensedKeeper(kp, sensors)
        p = Plant()
        out = []
        for _ in range(30):
            v = ctl(Measurement.from_plant(p, tau=[1.0, 0.5, 0.0]))
            out.append(v.copy())
            p.step(voltage=v, tau=[1.0, 0.5, 0.0])
        return np.array(out)

    plain = run(None)
    assert np.array_equal(run(Counting(N, H)), plain)            # perfect sensors change nothing
    assert Counting.calls == 8                                  # 30 steps at 1 ms, updates every 4 ms
    noisy = run(Sensors(N, H, seed=1, position={"sigma": 0.05},
                        linear_velocity={"sigma": 0.05, "latency": 1}))
    assert not np.array_equal(noisy, plain) and np.all(np.isfinite(noisy))


def test_the_counter_is_splitmix64_of_the_published_reference():
    # splitmix64 seeded 1234567 (Vigna's splitmix64.c; Rosetta Code "Pseudo-random numbers/Splitmix64"):
    # output j is the finaliser of state 1234567 + j * 0x9E3779B97F4A7C15
    want = [6457827717110365317, 3203168211198807973, 9817491932198370423, 4593380528125082431,
            16408922859458223821]
    got = [sn._mix((1234567 + 0x9E3779B97F4A7C15 * j) & (2 ** 64 - 1)) for j in range(1, 6)]
    assert got == want
    u1, u2 = sn.uniforms(1234567, 0)      # pair 0 of key 1234567 = outputs 1 and 2, 53 bits each
    assert (u1, u2) == (((want[0] >> 11) + 1) / 2 ** 53, (want[1] >> 11) / 2 ** 53)


def test_reseed_equals_a_sensor_built_with_that_seed_in_python_and_c():
    kw = dict(position={"sigma": 0.1}, joint_rates={"sigma": 0.2, "latency": 1})
    a, b = Sensors(N, H, seed=1, **kw), Sensors(N, H, seed=99, **kw)
    xs = truths(10)
    a.apply(0.0, xs[0])
    assert a.compiled is not None                 # state and a C twin that the reseed must drop
    a.reseed(99)
    for i, x in enumerate(xs):
        assert a.apply(0.01 * i, x).tobytes() == b.apply(0.01 * i, x).tobytes()
    require_native()
    a.reset()
    c = NativeSensors(b)
    fn, handle = a.compiled
    assert handle and fn
    for i, x in enumerate(xs):
        assert a.apply(0.01 * i, x).tobytes() == c.apply(0.01 * i, x).tobytes()


def test_the_compiled_loop_senses_as_the_python_loop():
    # the C sensors inside the compiled closed loop against the Python sensors in the reference loop
    require_native()
    from dataclasses import replace

    from urvm_mj.hydro import Step
    from urvm_mj.loop import Scenario, run
    sens = Sensors(N, H, seed=5, position={"sigma": 0.003, "latency": 2}, attitude={"sigma": 0.002},
                   linear_velocity={"sigma": 0.005, "rate": 10.0}, joint_rates={"quantum": 1e-3})
    sc = Scenario(duration=0.5, current=Step((0.2, 0.1, 0.0), ramp=0.2), sensors=sens, seed=5)
    a, b = run(sc), run(replace(sc, backend="python"))
    perfect = run(replace(sc, sensors=None))
    assert a.status == b.status == perfect.status == "ok", (a.message, b.message)
    for k in ("eta", "nu", "voltage", "wrench_cmd"):
        assert np.allclose(a.series[k], b.series[k], rtol=0, atol=1e-12), k
    assert not np.allclose(a.series["wrench_cmd"], perfect.series["wrench_cmd"])   # the noise reached it
