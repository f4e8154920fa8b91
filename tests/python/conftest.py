"""Hypothesis profiles of the property tests (test_hostile.py, test_threads.py).

"ci", the default, is deterministic (derandomize=True: the examples follow from each test's
source, so a run fails only for a reason) with a bounded number of examples, so that the hostile
input tests run in well under two minutes on two cores. "long" is a random search with many more
examples: `ISOTRACE_HYPOTHESIS_PROFILE=long pytest tests/python/test_hostile.py`.
"""

import os

try:
    from hypothesis import HealthCheck, settings
except ImportError:  # the tests that need Hypothesis say so themselves
    settings = None

if settings is not None:
    # calls into the compiled core vary in time with the machine's load: no deadline per example
    common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    settings.register_profile("ci", derandomize=True, database=None, max_examples=100, print_blob=True, **common)
    settings.register_profile("long", max_examples=2000, print_blob=True, **common)
    settings.load_profile(os.environ.get("ISOTRACE_HYPOTHESIS_PROFILE", "ci"))
