<?xml version="1.0"?>
<!--
  The Shadow Dexterous Hand (right hand, 5 fingers, 22 joints), converted by
  models/make_shadow_urdf.py (edit that script, not this file) from the MJCF and STL meshes
  of the gymnasium-robotics package (envs/assets/hand/robot.xml, shared*.xml, stls/hand/):
  made from gymnasium-robotics 1.4.2; source files (relative to envs/assets/):
    LICENSE.md  sha256 1f293999c0191f530033b34ed87763b1b9d4bf65913e4675bb79a71b5ea4e07b
    hand/robot.xml  sha256 d23af9f9ab8f0ad479964fd31663536d8866b129d82ef2f676165990a1c8514b
    hand/shared.xml  sha256 fbc404e52def67e38222a395fcc39c051eacc503dbf8e22a22a5bcce36992524
    hand/shared_asset.xml  sha256 95a9153e6bba4c555ad7cdcea746520eab38e0d57415fa9b3bfaf987dd0418f1
    stls/hand/F1.stl  sha256 a2d35742067f71e4888954d1aa55d043dbc6ec0c63f4cc715f339cb45fd13734
    stls/hand/F2.stl  sha256 0eeb932dcc102dd1fc6bef55fe83f6a74d97aebd32c34d6ee7020c19647306c5
    stls/hand/F3.stl  sha256 d11a521ae498e947491ba947df8f999136fdf1401d1ba86d594eec20da656ad1
    stls/hand/TH1_z.stl  sha256 83fd93c9e4c1bf240aa6def2e5fdf5b1adcf4e341c146b05313aeaa8c54fd36a
    stls/hand/TH2_z.stl  sha256 98e26cf013cd8d7f6ed890d3402ba0aceb11ec5c78779e388390ca2cddc7daf2
    stls/hand/TH3_z.stl  sha256 80aae0002a6684428278cf214a31040f7cd7aeb3e2e648bd4b68baa375c2d2ad
    stls/hand/knuckle.stl  sha256 a8a9c1659aa4391291531b46997ba5eeda1b36e597070ae8a3cd824159937aae
    stls/hand/lfmetacarpal.stl  sha256 b6901da4d4b93059c02b8803650ad484b3f31aebce46badfa411897d521a4877
    stls/hand/palm.stl  sha256 12593bcba03bbf278cd7d7db3ca79ba753ada3cb58ee93e725603e9b5e29fd0c
  LICENCE. gymnasium-robotics is MIT-licensed; its envs/assets/LICENSE.md, copied verbatim
  to models/shadow/LICENSE.md and to be kept with these files, says: "The model of the
  ShadowHand is based on models provided by ShadowRobot
  (https://github.com/shadow-robot/sr_common/tree/kinetic-devel/sr_description/hand/model),
  and on code used under the following license: (C) Vikash Kumar, CSE, UW. Licensed under
  Apache License, Version 2.0".

  CHANGES (Apache-2.0 section 4(b)). Converted from MJCF to URDF; the mount, forearm, wrist
  and the wrist joints WRJ1/WRJ0 removed (the palm is the root link); joints renamed to
  Shadow's numbering (MJCF J0..J4 -> J1..J5: FFJ1 distal ... FFJ4 abduction, LFJ5, THJ1 ...
  THJ5); meshes converted from STL (mm) to OBJ (m); collision geometry replaced by the convex
  hulls of the visual meshes (the palm: two hulls, split at its face y = -11.5 mm);
  effort limits from the MJCF actuators' forcerange [N m] (J1 of FF/MF/RF/LF: J2's, the
  tendon-coupled pair shares one actuator); velocity limits 2 rad/s (placeholder, not in the
  MJCF); fingertip frames at the MJCF sites S_*tip; palm frame palm_H added. Masses, inertias,
  positions, axes and ranges are the MJCF's.

  FRAMES. palm: the MJCF palm body (z from the wrist toward the fingers, x toward the thumb
  side and the first finger, -y out of the palm's face). palm_H: the palm frame H on the palm's
  face (z_H = -y_palm, the approach direction; y_H = +z_palm toward the fingers).
-->
<robot name="shadow_hand" xmlns:drake="http://drake.mit.edu">
  <material name="grey"><color rgba="0.85 0.85 0.87 1"/></material>
  <link name="palm">
    <inertial>
      <origin xyz="0.006 0 0.036" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="1.000000e-03" ixy="-8.956928e-20" ixz="4.290049e-20" iyy="1.000000e-03" iyz="6.568605e-20" izz="1.000000e-03"/>
    </inertial>
    <visual name="V_palm">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/palm.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="palm_hull0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/palm_hull0.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
    <collision name="palm_hull1">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/palm_hull1.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="ffknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.000000e-05" ixy="2.248024e-23" ixz="-3.024013e-24" iyy="1.000000e-05" iyz="-2.043266e-21" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_ffknuckle">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/knuckle.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="ffknuckle_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/ffknuckle_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="ffproximal">
    <inertial>
      <origin xyz="0 0 0.023" rpy="0 0 0"/>
      <mass value="0.014"/>
      <inertia ixx="1.000000e-05" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.000000e-05" iyz="-2.259007e-24" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_ffproximal">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F3.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="ffproximal_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/ffproximal_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="ffmiddle">
    <inertial>
      <origin xyz="0 0 0.011" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.000000e-05" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.000000e-05" iyz="0.000000e+00" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_ffmiddle">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F2.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="ffmiddle_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/ffmiddle_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="ffdistal">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1.000000e-05" ixy="7.995877e-26" ixz="1.884362e-23" iyy="1.000000e-05" iyz="-3.459957e-23" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_ffdistal">
      <origin xyz="0 0 0.001" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F1.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="ffdistal_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/ffdistal_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="mfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.000000e-05" ixy="2.248024e-23" ixz="-3.024013e-24" iyy="1.000000e-05" iyz="-2.043266e-21" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_mfknuckle">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/knuckle.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="mfknuckle_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/mfknuckle_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="mfproximal">
    <inertial>
      <origin xyz="0 0 0.023" rpy="0 0 0"/>
      <mass value="0.014"/>
      <inertia ixx="1.000000e-05" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.000000e-05" iyz="-2.259007e-24" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_mfproximal">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F3.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="mfproximal_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/mfproximal_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="mfmiddle">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.000000e-05" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.000000e-05" iyz="0.000000e+00" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_mfmiddle">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F2.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="mfmiddle_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/mfmiddle_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="mfdistal">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1.000000e-05" ixy="7.995877e-26" ixz="1.884362e-23" iyy="1.000000e-05" iyz="-3.459957e-23" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_mfdistal">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F1.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="mfdistal_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/mfdistal_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="rfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.000000e-05" ixy="2.248024e-23" ixz="-3.024013e-24" iyy="1.000000e-05" iyz="-2.043266e-21" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_rfknuckle">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/knuckle.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="rfknuckle_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/rfknuckle_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="rfproximal">
    <inertial>
      <origin xyz="0 0 0.023" rpy="0 0 0"/>
      <mass value="0.014"/>
      <inertia ixx="1.000000e-05" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.000000e-05" iyz="-2.259007e-24" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_rfproximal">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F3.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="rfproximal_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/rfproximal_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="rfmiddle">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.000000e-05" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.000000e-05" iyz="0.000000e+00" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_rfmiddle">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F2.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="rfmiddle_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/rfmiddle_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="rfdistal">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1.000000e-05" ixy="7.995877e-26" ixz="1.884362e-23" iyy="1.000000e-05" iyz="-3.459957e-23" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_rfdistal">
      <origin xyz="0 0 0.001" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F1.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="rfdistal_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/rfdistal_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="lfmetacarpal">
    <inertial>
      <origin xyz="-0.014 0.001 0.014" rpy="0 0 0"/>
      <mass value="0.075"/>
      <inertia ixx="1.000000e-05" ixy="5.243679e-22" ixz="-2.846518e-22" iyy="1.000000e-05" iyz="2.008308e-22" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_lfmetacarpal">
      <origin xyz="-0.016 0 -0.023" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lfmetacarpal.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="lfmetacarpal_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lfmetacarpal_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="lfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.000000e-05" ixy="2.248024e-23" ixz="-3.024013e-24" iyy="1.000000e-05" iyz="-2.043266e-21" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_lfknuckle">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/knuckle.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="lfknuckle_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lfknuckle_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="lfproximal">
    <inertial>
      <origin xyz="0 0 0.023" rpy="0 0 0"/>
      <mass value="0.014"/>
      <inertia ixx="1.000000e-05" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.000000e-05" iyz="-2.259007e-24" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_lfproximal">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F3.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="lfproximal_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lfproximal_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="lfmiddle">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.000000e-05" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.000000e-05" iyz="0.000000e+00" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_lfmiddle">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F2.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="lfmiddle_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lfmiddle_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="lfdistal">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1.000000e-05" ixy="7.995877e-26" ixz="1.884362e-23" iyy="1.000000e-05" iyz="-3.459957e-23" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_lfdistal">
      <origin xyz="0 0 0.001" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/F1.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="lfdistal_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/lfdistal_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="thbase">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1.000000e-05" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.000000e-05" iyz="0.000000e+00" izz="1.000000e-05"/>
    </inertial>
  </link>
  <link name="thproximal">
    <inertial>
      <origin xyz="0 0 0.017" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="1.000000e-05" ixy="-2.720207e-22" ixz="-1.523317e-24" iyy="1.000000e-05" iyz="1.937606e-24" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_thproximal">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/TH3_z.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="thproximal_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/thproximal_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="thhub">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="1.000000e-05" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.000000e-05" iyz="0.000000e+00" izz="1.000000e-05"/>
    </inertial>
  </link>
  <link name="thmiddle">
    <inertial>
      <origin xyz="0 0 0.016" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="1.000000e-05" ixy="7.188966e-24" ixz="2.940039e-23" iyy="1.000000e-05" iyz="1.191987e-24" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_thmiddle">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/TH2_z.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="thmiddle_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/thmiddle_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>
  <link name="thdistal">
    <inertial>
      <origin xyz="0 0 0.016" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="1.000000e-05" ixy="1.990941e-23" ixz="1.521560e-22" iyy="1.000000e-05" iyz="-2.522775e-23" izz="1.000000e-05"/>
    </inertial>
    <visual name="V_thdistal">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/TH1_z.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="thdistal_hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/thdistal_hull.obj"><drake:declare_convex/></mesh></geometry>
    </collision>
  </link>

  <joint name="FFJ4" type="revolute">
    <parent link="palm"/>
    <child link="ffknuckle"/>
    <origin xyz="0.033 0 0.095" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="2"/>
  </joint>
  <joint name="FFJ3" type="revolute">
    <parent link="ffknuckle"/>
    <child link="ffproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="2"/>
  </joint>
  <joint name="FFJ2" type="revolute">
    <parent link="ffproximal"/>
    <child link="ffmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="FFJ1" type="revolute">
    <parent link="ffmiddle"/>
    <child link="ffdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="MFJ4" type="revolute">
    <parent link="palm"/>
    <child link="mfknuckle"/>
    <origin xyz="0.011 0 0.099" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="2"/>
  </joint>
  <joint name="MFJ3" type="revolute">
    <parent link="mfknuckle"/>
    <child link="mfproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="2"/>
  </joint>
  <joint name="MFJ2" type="revolute">
    <parent link="mfproximal"/>
    <child link="mfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="MFJ1" type="revolute">
    <parent link="mfmiddle"/>
    <child link="mfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="RFJ4" type="revolute">
    <parent link="palm"/>
    <child link="rfknuckle"/>
    <origin xyz="-0.011 0 0.095" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="2"/>
  </joint>
  <joint name="RFJ3" type="revolute">
    <parent link="rfknuckle"/>
    <child link="rfproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="2"/>
  </joint>
  <joint name="RFJ2" type="revolute">
    <parent link="rfproximal"/>
    <child link="rfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="RFJ1" type="revolute">
    <parent link="rfmiddle"/>
    <child link="rfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="LFJ5" type="revolute">
    <parent link="palm"/>
    <child link="lfmetacarpal"/>
    <origin xyz="-0.017 0 0.044" rpy="0 0 0"/>
    <axis xyz="0.571 0 0.821"/>
    <limit lower="0" upper="0.785" effort="0.9" velocity="2"/>
  </joint>
  <joint name="LFJ4" type="revolute">
    <parent link="lfmetacarpal"/>
    <child link="lfknuckle"/>
    <origin xyz="-0.017 0 0.044" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="2"/>
  </joint>
  <joint name="LFJ3" type="revolute">
    <parent link="lfknuckle"/>
    <child link="lfproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="2"/>
  </joint>
  <joint name="LFJ2" type="revolute">
    <parent link="lfproximal"/>
    <child link="lfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="LFJ1" type="revolute">
    <parent link="lfmiddle"/>
    <child link="lfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="THJ5" type="revolute">
    <parent link="palm"/>
    <child link="thbase"/>
    <origin xyz="0.034 -0.009 0.029" rpy="0 0.785 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="2.3722" velocity="2"/>
  </joint>
  <joint name="THJ4" type="revolute">
    <parent link="thbase"/>
    <child link="thproximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.222" effort="1.45" velocity="2"/>
  </joint>
  <joint name="THJ3" type="revolute">
    <parent link="thproximal"/>
    <child link="thhub"/>
    <origin xyz="0 0 0.038" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.209" upper="0.209" effort="0.99" velocity="2"/>
  </joint>
  <joint name="THJ2" type="revolute">
    <parent link="thhub"/>
    <child link="thmiddle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.524" upper="0.524" effort="0.99" velocity="2"/>
  </joint>
  <joint name="THJ1" type="revolute">
    <parent link="thmiddle"/>
    <child link="thdistal"/>
    <origin xyz="0 0 0.032" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.571" upper="0" effort="0.81" velocity="2"/>
  </joint>

  <frame name="fftip" link="ffdistal" xyz="0 0 0.026" rpy="0 0 0"/>
  <frame name="mftip" link="mfdistal" xyz="0 0 0.026" rpy="0 0 0"/>
  <frame name="rftip" link="rfdistal" xyz="0 0 0.026" rpy="0 0 0"/>
  <frame name="lftip" link="lfdistal" xyz="0 0 0.026" rpy="0 0 0"/>
  <frame name="thtip" link="thdistal" xyz="0 0 0.0275" rpy="0 0 0"/>
  <frame name="palm_H" link="palm" xyz="0 -0.0115 0.05" rpy="1.570796327 0 0"/>
</robot>
