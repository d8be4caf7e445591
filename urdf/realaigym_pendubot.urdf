<?xml version="1.0"?>
<!--
  RealAIGym's double pendulum (pendubot), design C.1, model 1.0 as the
  simulation leaderboards (v2) use it: dfki-ric-underactuated-lab/double_pendulum,
  data/system_identification/identified_parameters/design_C.1/model_1.0/model_parameters.yml,
  with motor inertia, viscous damping and Coulomb friction zeroed (that is
  model 1.1, which leaderboard/*/simulation_v2/sim_parameters.py sets):

    m = [0.5234602302310271, 0.6255677234174437] kg, l = [0.2, 0.3] m,
    r = [0.2, 0.25569305436052964] m (each COM from its link's joint),
    I = [0.031887199591513114, 0.05086984812807257] kg m^2 about the joint axis,
    g = 9.81 m/s^2 (load with gravity=9.81, the default).

  A URDF holds the inertia about the centre of mass: I - m r^2 below (their
  own URDF writes the about-axis I there, which adds m r^2 to M). Links hang
  along -z and turn about +y, so q = 0 hangs straight down and q = (pi, 0) is
  upright, q2 relative to link 1, as in their plant. The "tip" link marks
  the end of link 2 (their score's end-effector). The shoulder is active
  (the transmission), limited to 6 N m as on the leaderboard; the elbow
  is passive (effort 0).
-->
<robot name="realaigym_pendubot">
  <link name="base"/>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <mass value="0.5234602302310271"/>
      <inertia ixx="0.010948790382272026" ixy="0" ixz="0" iyy="0.010948790382272026" iyz="0" izz="1e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.2"/></geometry>
      <material name="link1_blue"><color rgba="0.20 0.45 0.80 1"/></material>
    </visual>
  </link>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 -0.25569305436052964" rpy="0 0 0"/>
      <mass value="0.6255677234174437"/>
      <inertia ixx="0.009970894693799519" ixy="0" ixz="0" iyy="0.009970894693799519" iyz="0" izz="1e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.3"/></geometry>
      <material name="link2_orange"><color rgba="0.90 0.50 0.15 1"/></material>
    </visual>
  </link>

  <link name="tip"/>

  <joint name="shoulder" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="6.0" velocity="30"/>
  </joint>

  <joint name="elbow" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="0.0" velocity="30"/>
  </joint>

  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
  </joint>

  <transmission name="shoulder_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="shoulder_motor">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
