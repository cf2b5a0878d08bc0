# FANUC M-20iD/25 (two of them on the HIL testbed, spec §8; docs/bridge.md).
#
# Geometry: ROS-Industrial fanuc_m20id_support (urdf/m20id25_macro.xacro for
# the joint origins, axes, position limits and speeds; config/
# opw_parameters_m20id25.yaml for the OPW parameters), as quoted in
# shared/reference/testbed.md. Not the thesis's Table 3.2 DH parameters,
# which are garbled (a4 = a6 = -0.89 m, spec §8).
# Check: a1 + c2 + sqrt(c3^2 + a2^2) = 1.8306 m, the published 1 831 mm reach.
#
# Units in this file: metres and degrees. Joint values follow the URDF:
# J3 absolute (FANUC's controller measures J3 relative to J2; the bridge
# converts at the wire only).
#
# Acceleration and jerk limits are NOT published: the values below are
# conservative placeholders (time to full speed 0.5 s, to full acceleration
# 0.1 s). On the real testbed they are replaced by the controller's own,
# read with the Stream Motion limit request (robot_model.hpp,
# with_controller_limits).
name: fanuc-m20id25
geometry_source: >-
  ROS-Industrial fanuc_m20id_support: urdf/m20id25_macro.xacro (joint origins,
  axes, limits, speeds) and config/opw_parameters_m20id25.yaml (OPW)
joints:
  - {name: J1, origin_xyz: [0, 0, 0.425], origin_rpy_deg: [0, 0, 0], axis: [0, 0, 1],
     lower_deg: -170, upper_deg: 170, max_velocity_deg_s: 210,
     max_acceleration_deg_s2: 420, max_jerk_deg_s3: 4200}
  - {name: J2, origin_xyz: [0.075, 0, 0], origin_rpy_deg: [0, 0, 0], axis: [0, 1, 0],
     lower_deg: -100, upper_deg: 160, max_velocity_deg_s: 210,
     max_acceleration_deg_s2: 420, max_jerk_deg_s3: 4200}
  - {name: J3, origin_xyz: [0, 0, 0.840], origin_rpy_deg: [0, 90, 0], axis: [0, -1, 0],
     lower_deg: -190, upper_deg: 268.4, max_velocity_deg_s: 265,
     max_acceleration_deg_s2: 530, max_jerk_deg_s3: 5300}
  - {name: J4, origin_xyz: [-0.215, 0, 0.890], origin_rpy_deg: [0, 0, 0], axis: [0, 0, -1],
     lower_deg: -200, upper_deg: 200, max_velocity_deg_s: 420,
     max_acceleration_deg_s2: 840, max_jerk_deg_s3: 8400}
  - {name: J5, origin_xyz: [0, 0, 0], origin_rpy_deg: [0, 0, 0], axis: [0, -1, 0],
     lower_deg: -140, upper_deg: 140, max_velocity_deg_s: 420,
     max_acceleration_deg_s2: 840, max_jerk_deg_s3: 8400}
  - {name: J6, origin_xyz: [0, 0, 0.09], origin_rpy_deg: [0, 0, 0], axis: [0, 0, -1],
     lower_deg: -270, upper_deg: 270, max_velocity_deg_s: 720,
     max_acceleration_deg_s2: 1440, max_jerk_deg_s3: 14400}
flange: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}   # tool0 = link 6 frame
opw:
  a1: 0.075
  a2: -0.215
  b: 0.0
  c1: 0.425
  c2: 0.84
  c3: 0.89
  c4: 0.09
  offsets_deg: [0, 0, -90, 0, 0, 0]
  sign_corrections: [1, 1, -1, -1, -1, -1]
