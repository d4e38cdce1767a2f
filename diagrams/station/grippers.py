"""The RG2-like gripper's geometry that the station, the grasp's planners and motion use (m).

The tool frame is the middle of the finger tips (`models/urdf/rg2_gripper.urdf`), its z axis the
approach direction; the pads' centre lies PAD_SETBACK behind it along that axis.
"""

__all__ = [
    "FINGERED_GRIPPER",
    "GRIPPER_HALF_WIDTH",
    "GRIPPER_LENGTH",
    "GRIPPER_OPEN_WIDTH",
    "PAD_SETBACK",
]

FINGERED_GRIPPER = "rg2_gripper"
"""The end effector (a key of `rgb2dmp.diagrams.station.arm_models.END_EFFECTORS`) with
PD-controlled fingers: the station starts it open and gives it the tool_gripper ports."""

GRIPPER_OPEN_WIDTH = 0.106
"""The RG2-like gripper's opening at the start (m; each finger at half of it, 2 mm short of its
0.055 m limit): wide enough for the widest target, a 90 mm mug."""

PAD_SETBACK = 0.0425
"""Pad centres behind the finger tips along the approach (m; the gripper's ``grasp`` frame)."""

GRIPPER_HALF_WIDTH = 0.07
"""Half the gripper's width across the approach (m: the 130 mm body, plus margin)."""

GRIPPER_LENGTH = 0.28
"""From the finger tips back to the wrist's far side (m), the swept corridor's tail."""
