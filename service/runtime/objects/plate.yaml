# A dinner plate: 26 cm across, 2 cm thick. Frames and conventions as in mug.yaml.
name: plate
description: Dinner plate, 260 mm diameter, 20 mm tall.
shapes:
  - {type: cylinder, name: plate, radius: 0.13, height: 0.02, pose: {position: {x: 0, y: 0, z: 0.01}}}
human_grasps:
  - name: edge_palm_up
    T0_w: &edge [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.01], [0, 0, 0, 1]]
    # Fingers under the plate towards its centre, thumb on top.
    Tw_e: [[-1, 0, 0, 0.115], [0, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    # Roll (about the fingers, along the radius): the rim stays between thumb and fingers; pitch stays 0 (this
    # TSR's rotation centre is the plate's centre, so pitch would lift the hand off the edge).
    Bw: [[0, 0], [0, 0], [0, 0], [-0.35, 0.35], [0, 0], [-3.14159265, 3.14159265]]
  - name: edge_palm_down
    T0_w: *edge
    Tw_e: [[-1, 0, 0, 0.115], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]
    # Roll (about the fingers, along the radius): the rim stays between thumb and fingers; pitch stays 0 (this
    # TSR's rotation centre is the plate's centre, so pitch would lift the hand off the edge).
    Bw: [[0, 0], [0, 0], [0, 0], [-0.35, 0.35], [0, 0], [-3.14159265, 3.14159265]]
  - name: edge_side
    T0_w: *edge
    # Hand beside the rim, palm towards the centre, fingers down.
    Tw_e: [[0, 0, -1, 0.13], [0, -1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]
    # Roll (about the palm normal): fingers inclined from the vertical along the rim; pitch stays 0, it would
    # lift the palm off the rim.
    Bw: [[0, 0], [0, 0], [0, 0], [-0.35, 0.35], [0, 0], [-3.14159265, 3.14159265]]
  - name: bottom
    T0_w: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    Tw_e: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.038], [0, 0, 0, 1]]
    # Roll: the object stands on the tilted palm until it slides, at atan(mu); skin on ceramic or glass has
    # mu ~ 0.5-1 (Derler and Gerhardt 2012, Tribology Letters 45, review of skin friction), atan(0.5) = 27 deg >
    # 20 deg. With yaw over a full turn roll covers every direction of tilt, so pitch stays 0.
    Bw: [[-0.04, 0.04], [0, 0], [0, 0], [-0.35, 0.35], [0, 0], [-3.14159265, 3.14159265]]
robot_grasps:
  - name: robot_edge
    T0_w: *edge
    # Approach towards the centre, fingers closing across the plate's thickness.
    Tw_e: [[-1, 0, 0, 0.115], [0, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 1]]
    Bw: [[0, 0], [0, 0], [0, 0], [0, 0], [0, 0], [-3.14159265, 3.14159265]]
goals:
  - {name: table_front_flat, description: flat on a table in front, pose: {position: {x: 0.35, y: -0.2, z: 0.97}}}
  - {name: shelf_right_flat, description: flat on a shelf to the right, pose: {position: {x: 0.3, y: -0.45, z: 1.15}}}
  - name: rack_front_vertical
    description: upright in a dish rack in front
    pose: {position: {x: 0.35, y: -0.25, z: 1.1}, orientation: {x: 0.70710678, y: 0, z: 0, w: 0.70710678}}
  - name: cupboard_high_flat
    description: flat on a high cupboard shelf
    pose: {position: {x: 0.3, y: -0.2, z: 1.5}}
  - name: drainer_front_facing_left
    description: upright in a drainer in front, its face to the left
    pose: {position: {x: 0.35, y: -0.1, z: 1.1}, orientation: {x: -0.70710678, y: 0, z: 0, w: 0.70710678}}
