<!-- The planar biped of Geyer & Herr 2010 (IEEE TNSRE 18:263-273): seven segments (HAT, and a
     thigh, shank and foot per leg), 80 kg. Sagittal plane: x forward, z up; every hinge turns
     about +y, so a positive angle tilts a segment that points up toward +x (forward) and one
     that points down toward -x (backward). See docs/walker.md for the map to Geyer's angles.

     The root is the hip: slide x, slide z (the hip's height above the ground) and the trunk's
     pitch. Both hips sit at that one point. Each foot is a segment from the heel (0.04 m behind
     the ankle) to the ball (0.16 m ahead of it), with the ankle on it; its contact points are
     the sites heel_* and ball_*. Masses and inertias (about each centre of mass, rotation about
     y) are the model's; the geoms are for pictures only and have no mass and no contact.
     MuJoCo's contact and constraint stages are off: the ground is applied as forces. -->
<mujoco model="gh2010_walker">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81">
    <flag contact="disable" constraint="disable"/>
  </option>
  <size nuserdata="32"/>
  <default>
    <joint type="hinge" axis="0 1 0" damping="0" armature="0" limited="false"/>
    <geom type="capsule" size="0.03" contype="0" conaffinity="0" mass="0" rgba="0.7 0.7 0.75 1"/>
    <site size="0.015" rgba="0.9 0.2 0.2 1"/>
  </default>
  <worldbody>
    <body name="HAT" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="trunk" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0.35" mass="53.5" diaginertia="3.0 3.0 3.0"/>
      <geom name="HAT" fromto="0 0 0 0 0 0.8" size="0.06"/>
      <site name="HAT_com" pos="0 0 0.35"/>
      <body name="thigh_l" pos="0 0 0">
        <joint name="hip_l"/>
        <inertial pos="0 0 -0.2" mass="8.5" diaginertia="0.15 0.15 0.15"/>
        <geom name="thigh_l" fromto="0 0 0 0 0 -0.5" rgba="0.3 0.5 0.9 1"/>
        <body name="shank_l" pos="0 0 -0.5">
          <joint name="knee_l"/>
          <inertial pos="0 0 -0.2" mass="3.5" diaginertia="0.05 0.05 0.05"/>
          <geom name="shank_l" fromto="0 0 0 0 0 -0.5" rgba="0.3 0.5 0.9 1"/>
          <body name="foot_l" pos="0 0 -0.5">
            <joint name="ankle_l"/>
            <inertial pos="0.02 0 0" mass="1.25" diaginertia="0.005 0.005 0.005"/>
            <geom name="foot_l" fromto="-0.04 0 0 0.16 0 0" size="0.02" rgba="0.3 0.5 0.9 1"/>
            <site name="heel_l" pos="-0.04 0 0"/>
            <site name="ball_l" pos="0.16 0 0"/>
          </body>
        </body>
      </body>
      <body name="thigh_r" pos="0 0 0">
        <joint name="hip_r"/>
        <inertial pos="0 0 -0.2" mass="8.5" diaginertia="0.15 0.15 0.15"/>
        <geom name="thigh_r" fromto="0 0 0 0 0 -0.5" rgba="0.9 0.4 0.3 1"/>
        <body name="shank_r" pos="0 0 -0.5">
          <joint name="knee_r"/>
          <inertial pos="0 0 -0.2" mass="3.5" diaginertia="0.05 0.05 0.05"/>
          <geom name="shank_r" fromto="0 0 0 0 0 -0.5" rgba="0.9 0.4 0.3 1"/>
          <body name="foot_r" pos="0 0 -0.5">
            <joint name="ankle_r"/>
            <inertial pos="0.02 0 0" mass="1.25" diaginertia="0.005 0.005 0.005"/>
            <geom name="foot_r" fromto="-0.04 0 0 0.16 0 0" size="0.02" rgba="0.9 0.4 0.3 1"/>
            <site name="heel_r" pos="-0.04 0 0"/>
            <site name="ball_r" pos="0.16 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
