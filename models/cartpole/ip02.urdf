<?xml version="1.0"?>
<!--
  Cart-pole: Quanser IP02 linear servo cart with the long (24 inch) single inverted pendulum.

  Sources (SI units):
  * Pendulum, Quanser "IP01 and IP02 - Single Inverted Pendulum (SIP) User Manual" (document
    511, rev. 03), Table 6, "long" pendulum: M_p = 0.230 kg (with T-fitting), full length
    L_p = 0.6413 m, pivot to centre of gravity l_p = 0.3302 m, moment of inertia about the
    centre of gravity I_p = 7.88e-3 kg m^2.
  * Cart, Quanser's IP02 configuration script of the IP02 courseware (as quoted in public lab
    scripts; "WEIGHT" load configuration, the one used for balancing): cart mass
    M_c2 = 0.57 kg, cart weight M_w = 0.37 kg, motor rotor
    inertia J_m = 3.90e-7 kg m^2, planetary gear ratio K_g = 3.71, motor pinion radius
    r_mp = 6.35e-3 m, gearbox efficiency eta_g = 1.
  Modelling choices and approximations:
  * The cart link's mass is Quanser's equivalent mass
    J_eq = M_c2 + M_w + eta_g K_g^2 J_m / r_mp^2 = 0.94 + 0.1331266 = 1.0731266 kg: the cart moves
    horizontally, so the motor rotor's reflected inertia acts exactly like extra cart mass.
  * The input is the force on the cart in N (the real plant is driven by the motor voltage;
    motor electrics and back-EMF are not modelled).
  * Not modelled: the viscous damping B_eq = 5.4 N s/m (cart) and B_p = 0.0024 N m s/rad
    (pendulum) of the manual (Pinocchio ignores <dynamics>), Coulomb friction, the 0.814 m
    track limits (the <limit> below is not enforced).
  * The pendulum's inertia about its own long axis (izz) is not published: 1e-6 kg m^2 here;
    it does not enter the dynamics (the pendulum turns about y only). The cart's inertia does
    not enter either (it does not rotate); the values below only make a valid URDF.
  Coordinates: cart (m, along base x), pendulum (rad about y, 0 = upright; positive tips the
  pendulum towards +x). Gravity is the default -z (9.81 m/s^2).
-->
<robot name="cartpole_ip02" xmlns:umsctl="https://umsctl.org/urdf">
  <link name="base">
    <visual><origin xyz="0 0 -0.03"/><geometry><box size="0.9 0.02 0.02"/></geometry>
      <material name="track_grey"><color rgba="0.6 0.6 0.62 1"/></material></visual>
  </link>

  <joint name="cart" type="prismatic">
    <parent link="base"/><child link="cart"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.407" upper="0.407" effort="100" velocity="10"/>
  </joint>
  <link name="cart">
    <inertial><origin xyz="0 0 0"/><mass value="1.0731266414532829"/>
      <inertia ixx="1.0e-3" ixy="0" ixz="0" iyy="1.0e-3" iyz="0" izz="1.0e-3"/></inertial>
    <visual><geometry><box size="0.1 0.08 0.04"/></geometry>
      <material name="cart_blue"><color rgba="0.15 0.45 0.85 1"/></material></visual>
  </link>

  <joint name="pendulum" type="revolute">
    <parent link="cart"/><child link="pole"/>
    <origin xyz="0 0 0.03"/><axis xyz="0 1 0"/>
    <limit lower="-1000" upper="1000" effort="0" velocity="1000"/>
  </joint>
  <link name="pole">
    <inertial><origin xyz="0 0 0.3302"/><mass value="0.230"/>
      <inertia ixx="7.88e-3" ixy="0" ixz="0" iyy="7.88e-3" iyz="0" izz="1.0e-6"/></inertial>
    <visual><origin xyz="0 0 0.32065"/><geometry><cylinder radius="0.0064" length="0.6413"/></geometry>
      <material name="pole_orange"><color rgba="0.95 0.55 0.1 1"/></material></visual>
  </link>

  <umsctl:actuated joints="cart"/>
</robot>
