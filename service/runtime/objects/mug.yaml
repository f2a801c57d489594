# A coffee mug: 8.2 cm across, 9.5 cm tall, handle on +x. Object frame at the centre of the base, z up.
# Human grasps are TSRs of the palm frame (z out of the palm, x along the fingers, origin at the centre of the
# grip, 3.8 cm out of the palm for a 1.75 m person); robot grasps of r_gripper_tool_frame (x approach, y closing).
# Palm tilt (the Bw roll and pitch rows, radians) of the human grasps. A grasp of one kind tolerates some tilt of the
# hand on the object before it becomes another (the GRASP taxonomy, Feix et al. 2016, IEEE Trans. Human-Machine
# Systems 46(1), classifies grasps by opposition type and virtual fingers, each one over a range of hand
# orientations). The tilt is taken up by the forearm and wrist, which in everyday tasks use about 50 deg of
# pronation and of supination (Morrey et al. 1981, J. Bone Joint Surg. 63A), 5 deg flexion to 30 deg extension and
# 10 deg radial to 15 deg ulnar deviation (Palmer et al. 1985, J. Hand Surg. 10A): spans of 25-100 deg. We take
# +-20 deg (0.35 rad), a 40 deg span of the order of those functional ranges (the shoulder and elbow share the
# rest), as what a person accepts without changing grasp.
# Each grasp frees the tilt axis its contact allows (said at each grasp); the other stays 0 where tilting would lift
# the palm or the pads off the object, or where a full turn of yaw already covers it. At the default 22.5 deg
# spacing (pi/8) the range is gridded at -20, 0 and +20 deg: 3x the grasps of a fixed tilt.
name: mug
description: Ceramic coffee mug, 82 mm diameter, 95 mm tall, 330 g, D-shaped handle on +x.
shapes:
  - {type: cylinder, name: body, radius: 0.041, height: 0.095, pose: {position: {x: 0, y: 0, z: 0.0475}}}
  - {type: box, name: handle, size: {x: 0.022, y: 0.012, z: 0.07}, pose: {position: {x: 0.055, y: 0, z: 0.05}}}
human_grasps:
  - name: handle
    T0_w: &handle [[1, 0, 0, 0.063], [0, 1, 0, 0], [0, 0, 1, 0.05], [0, 0, 0, 1]]
    # Palm beside the handle (on its +y side), fingers through it towards the body, thumb up; yaw turns the
    # palm about the handle from facing -y to facing the body.
    Tw_e: [[-1, 0, 0, 0], [0, 0, -1, 0], [0, -1, 0, 0], [0, 0, 0, 1]]
    # Pitch (about the palm normal): fingers inclined up or down through the handle's opening; roll stays 0, it
    # would twist the fingers against the bar.
    Bw: [[0, 0], [0, 0], [-0.012, 0.012], [0, 0], [-0.35, 0.35], [-1.5708, 0.3]]
  - name: side_thumb_up
    T0_w: &body_middle [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.05], [0, 0, 0, 1]]
    # Power grasp round the body; yaw walks the hand round the axis, away from the handle.
    Tw_e: [[0, 0, -1, 0.003], [1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 0, 1]]
    # Roll (about the palm normal): an oblique wrap, the body's axis across the palm at an angle (Feix et al.'s
    # wraps hold a cylinder at varying angles); pitch stays 0, it would lift the palm off the curved side.
    Bw: [[0, 0], [0, 0], [-0.02, 0.02], [-0.35, 0.35], [0, 0], [0.8, 5.4832]]
  - name: side_thumb_down
    T0_w: *body_middle
    Tw_e: [[0, 0, -1, 0.003], [-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]]
    # Roll (about the palm normal): an oblique wrap, the body's axis across the palm at an angle (Feix et al.'s
    # wraps hold a cylinder at varying angles); pitch stays 0, it would lift the palm off the curved side.
    Bw: [[0, 0], [0, 0], [-0.02, 0.02], [-0.35, 0.35], [0, 0], [0.8, 5.4832]]
  - name: top
    T0_w: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.095], [0, 0, 0, 1]]
    # Claw over the opening, palm down.
    Tw_e: [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]
    # Pitch: the claw tipped forwards or back over the opening; with yaw over a full turn that covers every
    # direction of tilt, so roll stays 0.
    Bw: [[0, 0], [0, 0], [0, 0], [0, 0], [-0.35, 0.35], [-3.14159265, 3.14159265]]
  - name: bottom
    T0_w: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    # Flat hand under the base, palm up.
    Tw_e: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.038], [0, 0, 0, 1]]
    # Roll: the object stands on the tilted palm until it slides, at atan(mu); skin on ceramic or glass has
    # mu ~ 0.5-1 (Derler and Gerhardt 2012, Tribology Letters 45, review of skin friction), atan(0.5) = 27 deg >
    # 20 deg. With yaw over a full turn roll covers every direction of tilt, so pitch stays 0.
    Bw: [[0, 0], [0, 0], [0, 0], [-0.35, 0.35], [0, 0], [-3.14159265, 3.14159265]]
  - name: rim
    T0_w: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.085], [0, 0, 0, 1]]
    # Pinch of the wall just below the rim, fingers down the outside.
    Tw_e: [[0, 0, -1, 0.041], [0, -1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]
    # Roll (about the palm normal): the fingers inclined along the wall; pitch stays 0, it would lift the pads
    # off the wall.
    Bw: [[0, 0], [0, 0], [0, 0], [-0.35, 0.35], [0, 0], [0.8, 5.4832]]
robot_grasps:
  - name: robot_handle
    T0_w: *handle
    # Approach towards the body, fingers closing across the handle's bar.
    Tw_e: &approach_minus_x [[-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]
    Bw: [[0, 0], [0, 0], [-0.015, 0.015], [0, 0], [0, 0], [-0.3, 0.3]]
  - name: robot_side
    T0_w: *body_middle
    Tw_e: *approach_minus_x
    Bw: [[0, 0], [0, 0], [-0.02, 0.02], [0, 0], [0, 0], [0.8, 5.4832]]
  - name: robot_rim
    T0_w: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.09], [0, 0, 0, 1]]
    # From above, fingers closing radially on the wall.
    Tw_e: &approach_down_pinch_wall [[0, 1, 0, 0.041], [0, 0, -1, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]
    Bw: [[0, 0], [0, 0], [0, 0], [0, 0], [0, 0], [0.8, 5.4832]]
goals:
  - {name: shelf_right_upright, description: upright on a shelf to the right, pose: {position: {x: 0.3, y: -0.45, z: 1.2}}}
  - name: table_front_upright
    description: upright on a table in front, handle to the right
    pose: {position: {x: 0.35, y: -0.2, z: 1.0}, orientation: {x: 0, y: 0, z: -0.70710678, w: 0.70710678}}
  - name: rack_front_upside_down
    description: upside down on a drying rack in front
    pose: {position: {x: 0.4, y: -0.25, z: 1.1}, orientation: {x: 1, y: 0, z: 0, w: 0}}
  - name: counter_left_on_side
    description: on its side on a counter to the left
    pose: {position: {x: 0.35, y: 0.0, z: 1.1}, orientation: {x: 0.70710678, y: 0, z: 0, w: 0.70710678}}
  - {name: high_shelf_upright, description: upright on a high shelf, pose: {position: {x: 0.3, y: -0.2, z: 1.55}}}
user_study_goals:
  - {name: us_upright_front, pose: {position: {x: 0.42, y: -0.2, z: 1.0}}}
  - {name: us_upright_right, pose: {position: {x: 0.25, y: -0.5, z: 1.05}}}
  - {name: us_upright_high, pose: {position: {x: 0.35, y: -0.25, z: 1.45}}}
  - name: us_upright_handle_right
    pose: {position: {x: 0.35, y: 0.05, z: 1.05}, orientation: {x: 0, y: 0, z: -0.70710678, w: 0.70710678}}
  - name: us_upside_down_front
    pose: {position: {x: 0.4, y: -0.2, z: 1.15}, orientation: {x: 1, y: 0, z: 0, w: 0}}
  - name: us_upside_down_right
    pose: {position: {x: 0.25, y: -0.45, z: 1.15}, orientation: {x: 1, y: 0, z: 0, w: 0}}
  - name: us_upside_down_low
    pose: {position: {x: 0.3, y: -0.3, z: 1.02}, orientation: {x: 1, y: 0, z: 0, w: 0}}
  - name: us_side_front
    pose: {position: {x: 0.4, y: -0.15, z: 1.1}, orientation: {x: 0.70710678, y: 0, z: 0, w: 0.70710678}}
  - name: us_side_right
    pose: {position: {x: 0.3, y: -0.45, z: 1.1}, orientation: {x: -0.70710678, y: 0, z: 0, w: 0.70710678}}
  - name: us_side_high
    pose: {position: {x: 0.3, y: -0.25, z: 1.4}, orientation: {x: 0, y: 0.70710678, z: 0, w: 0.70710678}}
