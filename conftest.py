"""Repository-wide test settings: property tests without wall-clock deadlines (CI
machines are noisy) and derandomized, so a CI run is reproducible."""
from hypothesis import settings

settings.register_profile('auv', deadline=None, derandomize=True, print_blob=True)
settings.load_profile('auv')
