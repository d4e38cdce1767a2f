# Clutter: the table scene seen from above, the RG2-like gripper approaching along -z.
# The camera arm stands on a 1.5 m pedestal to look down on the table from 0.5-1.0 m.
task: clutter
scene_seed: 0
plant_config:
  time_step: 0.002
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
viewpoint:
  distance: 0.68
camera_arm:
  X_WB:
    translation: [-0.45, 0.3, 1.5]
    rotation: !Rpy {deg: [0.0, 0.0, 0.0]}
# The tool arm stands in front of the table's near edge, below the top, so that it reaches the
# whole viewed area of the top with the gripper pointing down; the first seed is the posture
# family that occludes the camera least (about 10 % of the image on average).
tool_arm:
  X_WB:
    translation: [-0.3, -0.15, 0.6]
    rotation: !Rpy {deg: [0.0, 0.0, 0.0]}
  q_seeds:
  - [0.1222, -1.8675, 1.9373, -1.6406, -1.5708, 0.1222]
  - [-2.4435, -1.2741, -1.9373, -1.5010, 1.5708, 0.6981]
tool_home_offset: [0.3, 0.2, -0.2]
sim_duration: 6.0
clutter_scene:
  table_top_z: 0.72
  table_centre_x: 0.05
