"""DSAC (DSAC-T): the algorithm, its networks and the distributional maths; the cost-critic base."""

from sb3_dsach.dsac.cost_critics import CostCriticDSAC
from sb3_dsach.dsac.dsac import DSAC
from sb3_dsach.dsac.policies import DSACHPolicy, DSACPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["DSAC", "CostCriticDSAC", "DSACHPolicy", "DSACPolicy", "MlpPolicy", "MultiInputPolicy"]
