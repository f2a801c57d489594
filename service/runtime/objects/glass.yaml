# A drinking glass: 7 cm across, 13 cm tall. Frames and conventions as in mug.yaml.
name: glass
description: Straight tumbler, 70 mm diameter, 130 mm tall.
shapes:
  - {type: cylinder, name: body, radius: 0.035, height: 0.13, pose: {position: {x: 0, y: 0, z: 0.065}}}
human_grasps:
  - name: side_thumb_up
    T0_w: &body_middle [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.065], [0, 0, 0, 1]]
    Tw_e: [[0, 0, -1, 0], [1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 0, 1]]
    # Roll (about the palm normal): an oblique wrap, the body's axis across the palm at an angle (Feix et al.'s
    # wraps hold a cylinder at varying angles); pitch stays 0, it would lift the palm off the curved side.
    Bw: [[0, 0], [0, 0], [-0.035, 0.035], [-0.35, 0.35], [0, 0], [-3.14159265, 3.14159265]]
  - name: side_thumb_down
    T0_w: *body_middle
    Tw_e: [[0, 0, -1, 0], [-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]]
    # Roll (about the palm normal): an oblique wrap, the body's axis across the palm at an angle (Feix et al.'s
    # wraps hold a cylinder at varying angles); pitch stays 0, it would lift the palm off the curved side.
    Bw: [[0, 0], [0, 0], [-0.035, 0.035], [-0.35, 0.35], [0, 0], [-3.14159265, 3.14159265]]
  - name: top
    T0_w: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.13], [0, 0, 0, 1]]
    Tw_e: [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]
    # Pitch: the claw tipped forwards or back over the opening; with yaw over a full turn that covers every
    # direction of tilt, so roll stays 0.
    Bw: [[0, 0], [0, 0], [0, 0], [0, 0], [-0.35, 0.35], [-3.14159265, 3.14159265]]
  - name: bottom
    T0_w: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    Tw_e: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.038], [0, 0, 0, 1]]
    # Roll: the object stands on the tilted palm until it slides, at atan(mu); skin on ceramic or glass has
    # mu ~ 0.5-1 (Derler and Gerhardt 2012, Tribology Letters 45, review of skin friction), atan(0.5) = 27 deg >
    # 20 deg. With yaw over a full turn roll covers every direction of tilt, so pitch stays 0.
    Bw: [[0, 0], [0, 0], [0, 0], [-0.35, 0.35], [0, 0], [-3.14159265, 3.14159265]]
  - name: rim
    T0_w: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.12], [0, 0, 0, 1]]
    Tw_e: [[0, 0, -1, 0.035], [0, -1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]
    # Roll (about the palm normal): the fingers inclined along the wall; pitch stays 0, it would lift the pads
    # off the wall.
    Bw: [[0, 0], [0, 0], [0, 0], [-0.35, 0.35], [0, 0], [-3.14159265, 3.14159265]]
robot_grasps:
  - name: robot_side
    T0_w: *body_middle
    Tw_e: [[-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]
    Bw: [[0, 0], [0, 0], [-0.035, 0.035], [0, 0], [0, 0], [-3.14159265, 3.14159265]]
  - name: robot_rim
    T0_w: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.12], [0, 0, 0, 1]]
    Tw_e: [[0, 1, 0, 0.035], [0, 0, -1, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]
    Bw: [[0, 0], [0, 0], [0, 0], [0, 0], [0, 0], [-3.14159265, 3.14159265]]
goals:
  - {name: shelf_right_upright, description: upright on a shelf to the right, pose: {position: {x: 0.3, y: -0.45, z: 1.2}}}
  - {name: table_front_upright, description: upright on a table in front, pose: {position: {x: 0.4, y: -0.15, z: 0.95}}}
  - name: rack_front_upside_down
    description: upside down on a drying rack in front
    pose: {position: {x: 0.4, y: -0.25, z: 1.1}, orientation: {x: 1, y: 0, z: 0, w: 0}}
  - name: counter_left_on_side
    description: on its side on a counter to the left
    pose: {position: {x: 0.35, y: 0.1, z: 1.05}, orientation: {x: 0.70710678, y: 0, z: 0, w: 0.70710678}}
  - {name: high_shelf_upright, description: upright on a high shelf, pose: {position: {x: 0.3, y: -0.2, z: 1.55}}}
