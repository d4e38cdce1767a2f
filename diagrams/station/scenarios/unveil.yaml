# Unveiling: the vine scene, the camera 0.68 m from the vine plane, the unveiling gripper.
# Loaded by rgb2dmp.diagrams.station.scenario.LoadScenario on top of the Scenario defaults.
task: unveil
scene_seed: 0
plant_config:
  time_step: 0.002
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
camera:
  name: camera
  width: 640
  height: 480
  focal: !FocalLength {x: 615.0, y: 615.0}
  rgb: true
  depth: true
  label: true
  X_PB:
    base_frame: camera_mount::camera_optical
viewpoint:
  distance: 0.68
  yaw_deg: 0.0
  pitch_deg: 0.0
camera_arm:
  X_WB:
    translation: [-1.25, 0.0, 0.8]
    rotation: !Rpy {deg: [0.0, 0.0, 0.0]}
# The tool arm stands to the camera's right (world -y), reaching the whole viewed area with the
# gripper along +x; its first seed is the posture family that occludes the camera least (about
# 6 % of the image on average over the area, 15 % with the tool at the view centre).
tool_arm:
  X_WB:
    translation: [-0.6, -0.3, 0.7]
    rotation: !Rpy {deg: [0.0, 0.0, 0.0]}
  q_seeds:
  - [0.4887, 0.6632, -1.9897, -1.8151, -2.0595, 0.0]
tool_home_offset: [0.3, 0.2, -0.2]
sim_duration: 6.0
scene_config:
  background: white
