"""Suite-wide settings.

Hypothesis: no deadline and no too-slow health check, in every test that does not say
otherwise. Both are wall-clock thresholds, and a test must not fail because the machine is
loaded or slow (the project keeps timings in bench/, never in tests).
"""

from hypothesis import HealthCheck, settings

settings.register_profile("contourlab", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("contourlab")
