# Grasp: the clutter table scene seen from above, the RG2-like gripper horizontal (planar grasps).
# The camera arm stands on a 1.5 m pedestal to look down on the table from 0.5-1.0 m.
task: grasp
scene_seed: 0
# 5 ms SAP steps: on 4 grasp episodes (2-core machine, CPU time) the simulation runs 2.5-3 times
# faster than at 2 ms with the same outcomes and slips (about 2 mm over the 10 cm lift); the
# objects stay compliant hydroelastic on the rigid table (rigid objects on point contact rock and
# creep ~12 mm in 1 s at rest; rigid objects on a compliant table are slower than this).
plant_config:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
viewpoint:
  distance: 0.68
camera_arm:
  X_WB:
    translation: [-0.45, 0.3, 1.5]
    rotation: !Rpy {deg: [0.0, 0.0, 0.0]}
# The tool arm stands behind the table's near edge, 3 cm above the top, so that it reaches the
# table's middle with the gripper horizontal at the grasp height (the planar grasp: approach axis
# along a yaw within +-90 deg of world +x, wrist above the approach axis, the wrist's lowest
# point 4 mm above the top at a 42 mm grasp height); the first seed is that posture. Home: the
# tool 0.25 m in front of the view centre (towards the robots), 0.2 m to its right (world -y)
# and 0.25 m above the top, out of the camera's view while the image is taken.
tool_arm:
  X_WB:
    translation: [-0.55, 0.0, 0.75]
    rotation: !Rpy {deg: [0.0, 0.0, 0.0]}
  q_seeds:
  - [-0.3336, -1.1356, 2.3547, 5.0631, 1.2376, -1.5707]
tool_home_offset: [0.2, 0.25, -0.25]
sim_duration: 6.0
scene_config:
  table_top_z: 0.72
  table_centre_x: 0.05
