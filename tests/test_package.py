"""The installed package works from any directory and ships its MJCF."""
import subprocess
import sys


def test_import_from_another_directory_finds_the_shipped_model(tmp_path):
    code = ("import urvm_mj, urvm_mj.mjcf as m; p = urvm_mj.Plant(); "
            "print(m.path('urvm.xml').is_file(), p.n_joints, p.n_thrusters)")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "3", "4"]
