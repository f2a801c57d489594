# A water pitcher: 14 cm across, 22 cm tall, handle on +x. Frames and conventions as in mug.yaml.
name: pitcher
description: Water pitcher, 140 mm diameter, 220 mm tall, handle on +x; too wide for a hand or the PR2 gripper to close round.
shapes:
  - {type: cylinder, name: body, radius: 0.07, height: 0.22, pose: {position: {x: 0, y: 0, z: 0.11}}}
  - {type: box, name: handle, size: {x: 0.03, y: 0.015, z: 0.12}, pose: {position: {x: 0.09, y: 0, z: 0.12}}}
human_grasps:
  - name: handle
    T0_w: &handle [[1, 0, 0, 0.1], [0, 1, 0, 0], [0, 0, 1, 0.12], [0, 0, 0, 1]]
    # Palm on the handle's +y side, fingers through it towards the body; yaw turns the palm about the handle.
    Tw_e: [[-1, 0, 0, 0], [0, 0, -1, 0], [0, -1, 0, 0], [0, 0, 0, 1]]
    # Pitch (about the palm normal): fingers inclined up or down through the handle's opening; roll stays 0, it
    # would twist the fingers against the bar.
    Bw: [[0, 0], [0, 0], [-0.03, 0.03], [0, 0], [-0.35, 0.35], [-1.5708, 0.3]]
  - name: handle_other_side
    T0_w: *handle
    # Palm on the handle's -y side.
    Tw_e: [[-1, 0, 0, 0], [0, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 1]]
    # Pitch (about the palm normal): fingers inclined up or down through the handle's opening; roll stays 0, it
    # would twist the fingers against the bar.
    Bw: [[0, 0], [0, 0], [-0.03, 0.03], [0, 0], [-0.35, 0.35], [-0.3, 1.5708]]
  - name: rim
    T0_w: &below_rim [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.21], [0, 0, 0, 1]]
    Tw_e: [[0, 0, -1, 0.07], [0, -1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]
    # Roll (about the palm normal): the fingers inclined along the wall; pitch stays 0, it would lift the pads
    # off the wall.
    Bw: [[0, 0], [0, 0], [0, 0], [-0.35, 0.35], [0, 0], [0.8, 5.4832]]
  - name: bottom
    T0_w: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    Tw_e: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.038], [0, 0, 0, 1]]
    # Roll: the object stands on the tilted palm until it slides, at atan(mu); skin on ceramic or glass has
    # mu ~ 0.5-1 (Derler and Gerhardt 2012, Tribology Letters 45, review of skin friction), atan(0.5) = 27 deg >
    # 20 deg. With yaw over a full turn roll covers every direction of tilt, so pitch stays 0.
    Bw: [[-0.02, 0.02], [0, 0], [0, 0], [-0.35, 0.35], [0, 0], [-3.14159265, 3.14159265]]
robot_grasps:
  - name: robot_handle
    T0_w: *handle
    Tw_e: [[-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]
    Bw: [[0, 0], [0, 0], [-0.03, 0.03], [0, 0], [0, 0], [-0.3, 0.3]]
  - name: robot_rim
    T0_w: *below_rim
    Tw_e: [[0, 1, 0, 0.07], [0, 0, -1, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]
    Bw: [[0, 0], [0, 0], [0, 0], [0, 0], [0, 0], [0.8, 5.4832]]
goals:
  - name: table_front_upright
    description: upright on a table in front, handle to the right
    pose: {position: {x: 0.35, y: -0.15, z: 0.97}, orientation: {x: 0, y: 0, z: -0.70710678, w: 0.70710678}}
  - {name: counter_right_upright, description: upright on a counter to the right, pose: {position: {x: 0.3, y: -0.4, z: 1.05}}}
  - name: fridge_shelf_handle_out
    description: upright on a fridge shelf, handle towards the person
    pose: {position: {x: 0.4, y: -0.25, z: 1.2}, orientation: {x: 0, y: 0, z: 1, w: 0}}
  - name: pour_front_tilted
    description: handle to the right, tilted 30 degrees about y to pour into a glass in front
    pose: {position: {x: 0.4, y: -0.2, z: 1.15}, orientation: {x: -0.18301270, y: 0.18301270, z: -0.68301270, w: 0.68301270}}
  - name: shelf_left_upright
    description: upright on a shelf to the left
    pose: {position: {x: 0.35, y: 0.0, z: 1.15}, orientation: {x: 0, y: 0, z: 0.70710678, w: 0.70710678}}
