# Importers of real data (docs/aria.md). Every key has the same default in the code.
import:
  aria:
    camera_label: camera-rgb
    width: 256                # output image size (pinhole, undistorted)
    height: 256
    undistort: true           # FisheyeRadTanThinPrism -> centred pinhole
    pinhole_focal_px: 0       # output focal length; 0: the fisheye f scaled to the output width
    calibration_width: 0      # image width the calibration describes; 0: the frames' width
    pinhole_K: []             # undistort=false: [fx, fy, cx, cy] of the frames as given
    episode_length_s: 30      # long recordings are split into episodes of this length
    min_episode_s: 2          # shorter runs/tails are dropped (counted in the summary)
    trajectory_max_gap_s: 0.05  # larger holes in closed_loop_trajectory.csv give no pose
    frames_without_pose: error  # error | drop
    hand_frame: grasp         # grasp (geometry/grasp_frame.h, the robot's convention) | palm_normal (x = wrist - palm, z = palm normal) | device_wrist
    grasp_depth_m: 0.042      # grasp frame: origin this far in front of the palm centre along its normal
    hand_origin: palm         # palm | wrist (palm_normal frame)
    max_hand_gap_s: 0.25      # interpolate hands across holes up to this; longer: masked (episode split)
    stale_tolerance_m: 1.0e-7 # a sample equal to the previous one within this is stale
    grip_closed_m: 0.02       # thumb tip to mean(index, middle tip) distance -> grip 1
    grip_open_m: 0.08         # ... -> grip 0
    compression: 4
  robot:
    frame: camera             # camera: episode world = ego camera | model: the model's world
    width: 0                  # 0: images as stored
    height: 0
    compression: 4
    left:
      joints: [left_j1, left_j2, left_j3, left_j4, left_j5, left_j6]
      ee: left_ee             # site (or body) of the end effector
      ee_offset: [0, 0, 0]    # in the ee element's frame (URDF: link6 + [0.145, 0, 0])
      gripper_column: gripper_left
    right:
      joints: [right_j1, right_j2, right_j3, right_j4, right_j5, right_j6]
      ee: right_ee
      ee_offset: [0, 0, 0]
      gripper_column: gripper_right
  egoverse:                   # import-egoverse / export-egoverse (docs/egoverse.md)
    intrinsics: ""            # "" : the episode's attributes.intrinsics, else the Aria constant | aria | FILE
    extrinsics: identity      # identity | FILE with T_base_cam_left / T_base_cam_right (robot EE poses in arm-base frames)
    width: 0                  # 0: images as stored
    height: 0
    grasp_depth_m: 0.042      # hands: grasp-frame origin in front of the palm centre (as import.aria)
    grip_closed_m: 0.02       # thumb tip to mean(index, middle tip) distance -> grip 1
    grip_open_m: 0.08         # ... -> grip 0
    gripper_open: 0           # robot gripper value meaning open (closure 0)
    gripper_closed: 1         # ... meaning closed (closure 1)
    robot_pose: obs           # obs | cmd: which robot EE pose ({side}.obs_ee_pose / cmd_ee_pose) is recorded
    compression: 4
  tracks:
    align: index              # index | timestamps
    offset: 0                 # index: episode frame of tracker frame 0
    stride: 1                 # index: episode frames per tracker frame
    time_tolerance_s: 0.005
    world: first_frame        # first_frame: tie tracker world to episode by the first camera | identity
    max_position_error_m: 0.02
    max_rotation_error_deg: 1.0
