"""Joint fits: several scene files fitted as one problem, sharing the values they name alike
(the rig, the lights, the light model, a material of one name). See calib.joint.fit."""

from .fit import JointFit, fit_joint, setup_joint
from .merge import JointError, Merged, merge

__all__ = ["JointError", "JointFit", "Merged", "fit_joint", "merge", "setup_joint"]
