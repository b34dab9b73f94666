"""Hypothesis profiles of the fuzz suite, chosen with ``HYPOTHESIS_PROFILE`` (default ``ci``).

- ``ci``: the default of ``pytest``: 30 examples per property, derandomized (the same examples on
  every run, so CI is deterministic), a 10 s deadline per example (generous: the machine may be shared).
- ``sanitize``: the short run of ``.ci/sanitize`` under ASan/UBSan (10 examples, no deadline: the
  instrumented process is slower).
- ``long``: on demand, ``HYPOTHESIS_PROFILE=long pytest tests/fuzz``: 1000 random examples per
  property (new ones every run), a 30 s deadline.
"""
import faulthandler
import os
import sys
from datetime import timedelta

import pytest
from hypothesis import HealthCheck, settings

_common = dict(suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
               database=None, print_blob=True)
settings.register_profile("ci", max_examples=30, derandomize=True, deadline=timedelta(seconds=10), **_common)
settings.register_profile("sanitize", max_examples=10, derandomize=True, deadline=None, **_common)
settings.register_profile("long", max_examples=1000, deadline=timedelta(seconds=30), **_common)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(autouse=True)
def _watchdog():
    """A hang is a failure too: a fuzz test still running after FUZZ_TEST_TIMEOUT s (default 300)
    dumps every thread's traceback and ends the process (a hang inside C cannot be interrupted)."""
    # the process's own stderr: pytest may have replaced sys.stderr by an object without a file descriptor
    faulthandler.dump_traceback_later(float(os.environ.get("FUZZ_TEST_TIMEOUT", "300")), exit=True,
                                      file=sys.__stderr__)
    yield
    faulthandler.cancel_dump_traceback_later()
