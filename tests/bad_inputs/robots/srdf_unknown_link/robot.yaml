# What tamp-tether needs to know about this robot beyond its URDF.
# Angles [rad], lengths [m].
name: nextage
urdf:
  gripper: robot.urdf
# link pairs never checked for collision (written by make_urdf.py, see README)
srdf:
  gripper: robot.srdf
root_link: WAIST
torso_joints: [CHEST_JOINT0, HEAD_JOINT0, HEAD_JOINT1]
arms:
  rarm:
    joints: [RARM_JOINT0, RARM_JOINT1, RARM_JOINT2, RARM_JOINT3, RARM_JOINT4, RARM_JOINT5]
    tcp: rarm_tcp
    hand_link: rarm_hand
  larm:
    joints: [LARM_JOINT0, LARM_JOINT1, LARM_JOINT2, LARM_JOINT3, LARM_JOINT4, LARM_JOINT5]
    tcp: larm_tcp
    hand_link: larm_hand
# Home: left (15, 0, -143, 0, 0, 0) deg, right J0 -15 deg, J2 -143 deg, chest 0.
home:
  LARM_JOINT0: 0.261799
  LARM_JOINT2: -2.495821
  RARM_JOINT0: -0.261799
  RARM_JOINT2: -2.495821
gripper:
  jaw_max: 0.085        # full opening
  finger_length: 0.06   # along the approach axis, from the fingertip
  tcp_to_tip: 0.015     # TCP -> fingertip along the approach axis
suction:
  cup_radius: 0.022
