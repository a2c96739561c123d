"""DSACH (DSAC-H): DSAC with cost critics whose actor follows the harmonic gradient."""

from sb3_dsach.dsach.dsach import DSACH
from sb3_dsach.dsach.harmonic import harmonic_gradient, solve_harmonic

__all__ = ["DSACH", "harmonic_gradient", "solve_harmonic"]
