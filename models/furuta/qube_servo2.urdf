<?xml version="1.0"?>
<!--
  Furuta (rotary inverted) pendulum: Quanser QUBE-Servo 2 with its rotary pendulum module.

  Sources (SI units):
  * Quanser's QUBE-Servo 2 rotary-pendulum parameter script (qube2_rotpen_param.m of the
    QUBE-Servo 2 courseware, as quoted in public lab scripts): rotary arm mass m_r = 0.095 kg,
    arm length (pivot to end of the metal rod) L_r = 0.085 m; pendulum link mass
    m_p = 0.024 kg, pendulum length L_p = 0.129 m. QUBE-Servo 2 parameter table (as quoted in
    the same scripts): motor rotor inertia J_m = 4.0e-6 kg m^2, module attachment hub mass
    m_h = 0.0106 kg and inertia J_h = 0.6e-6 kg m^2. The QUBE-Servo 3 user manual's Table 2.2
    lists the same arm, pendulum and hub values (its rotor, 1.4e-6 kg m^2, is a different motor).
  Modelling choices and approximations:
  * Arm and pendulum are uniform thin rods (the manual gives masses and lengths only): arm
    centre of mass at L_r / 2 with m_r L_r^2 / 12 = 5.7197917e-5 kg m^2 about it (so
    m_r L_r^2 / 3 = 2.287917e-4 about the motor axis; Quanser's script writes
    J_r = m_r L_r^2 / 12 "about pivot", which omits the parallel-axis term); pendulum centre of
    mass at L_p / 2 = 0.0645 m from its pivot with m_p L_p^2 / 12 = 3.3282e-5 kg m^2 about it.
  * The pendulum pivot is at the end of the arm (distance L_r from the motor axis).
  * Rotor and hub turn with the arm (direct drive): J_m + J_h = 4.6e-6 kg m^2 on the arm axis.
  * The input is the motor torque on the arm in N m (the real plant is driven by the voltage;
    motor electrics are not modelled). Not modelled: the viscous damping D_r = 0.0015 and
    D_p = 0.0005 N m s/rad of Quanser's script (Pinocchio ignores <dynamics>), the cable.
  * Inertias about the rods' own long axes are not published: 1e-8 kg m^2 (pendulum izz;
    it enters M11 as izz cos^2(pendulum)) and 1e-9 kg m^2 (arm ixx, which does not enter).
  Coordinates: arm (rad about the vertical base z axis), pendulum (rad about the arm's axis,
  0 = upright). Gravity is the default -z (9.81 m/s^2).
-->
<robot name="furuta_qube_servo2" xmlns:umsctl="https://umsctl.org/urdf">
  <link name="base">
    <visual><origin xyz="0 0 0.05"/><geometry><box size="0.102 0.102 0.102"/></geometry>
      <material name="qube_black"><color rgba="0.12 0.12 0.12 1"/></material></visual>
  </link>

  <joint name="arm" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.115"/><axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="1" velocity="1000"/>
  </joint>
  <link name="arm">
    <inertial><origin xyz="0.0425 0 0"/><mass value="0.095"/>
      <inertia ixx="1.0e-9" ixy="0" ixz="0" iyy="5.719791666666667e-5" iyz="0" izz="5.719791666666667e-5"/></inertial>
    <visual><origin xyz="0.0425 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.003" length="0.085"/></geometry>
      <material name="arm_silver"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <!-- Motor rotor and module attachment hub on the arm axis (J_m + J_h about z). -->
  <joint name="hub_mount" type="fixed">
    <parent link="arm"/><child link="rotor_hub"/><origin xyz="0 0 0"/>
  </joint>
  <link name="rotor_hub">
    <inertial><origin xyz="0 0 0"/><mass value="0.0106"/>
      <inertia ixx="2.3e-6" ixy="0" ixz="0" iyy="2.3e-6" iyz="0" izz="4.6e-6"/></inertial>
    <visual><geometry><cylinder radius="0.0111" length="0.01"/></geometry>
      <material name="hub_red"><color rgba="0.8 0.15 0.15 1"/></material></visual>
  </link>

  <joint name="pendulum" type="revolute">
    <parent link="arm"/><child link="pendulum"/>
    <origin xyz="0.085 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1000" upper="1000" effort="0" velocity="1000"/>
  </joint>
  <link name="pendulum">
    <inertial><origin xyz="0 0 0.0645"/><mass value="0.024"/>
      <inertia ixx="3.3282e-5" ixy="0" ixz="0" iyy="3.3282e-5" iyz="0" izz="1.0e-8"/></inertial>
    <visual><origin xyz="0 0 0.0645"/><geometry><cylinder radius="0.0032" length="0.129"/></geometry>
      <material name="pendulum_red"><color rgba="0.85 0.15 0.15 1"/></material></visual>
  </link>

  <umsctl:actuated joints="arm"/>
</robot>
