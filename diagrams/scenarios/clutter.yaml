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
tool_arm:
  X_WB:
    translation: [-0.35, -0.3, 0.72]
    rotation: !Rpy {deg: [0.0, 0.0, 0.0]}
tool_home_offset: [0.3, 0.2, -0.2]
sim_duration: 6.0
clutter_scene:
  table_top_z: 0.72
  table_centre_x: 0.05
