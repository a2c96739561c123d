"""DSACLag: the Lagrangian baseline, DSAC with cost critics and a learned multiplier."""

from sb3_dsach.dsaclag.dsaclag import DSACLag
from sb3_dsach.dsaclag.lagrangian import LagrangeMultiplier, PIDLagrangian

__all__ = ["DSACLag", "LagrangeMultiplier", "PIDLagrangian"]
