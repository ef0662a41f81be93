<!-- Adroit grasp-and-relocate scene for interrep-mjx.
     Derived from gymnasium-robotics' adroit_relocate.xml / adroit_assets.xml
     (C) Vikash Kumar, Apache License 2.0; see NOTICE.md and LICENSE-APACHE-2.0.txt.
     Changes: visual STL meshes, textures, touch sensors and self-collision
     pairs removed (the hand is drawn and collides as its primitive collision
     geoms); geom margins set to 0 (MJX mesh collisions need it); collision bits
     re-assigned (hand 1, object 2, table); object slot is a free body whose geoms
     the object pipeline adds; solver options are set by the environment config. -->
<mujoco model="interrep_adroit_grasp">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002"/>
  <visual>
    <global offwidth="640" offheight="640"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
  </visual>
  <default>
      <joint limited="true" margin="0.01" armature="0.001" damping="0.05" frictionloss="0.001"/>
      <geom friction="1 0.5 0.01" margin="0" contype="0" conaffinity="0"/>
      <site size="0.005 0 0" rgba="0.4 0.9 0.4 1"/>
      <tendon limited="true"/>
      <general ctrllimited="true" ctrlrange="-1 1"/>
      <default class="DC_Hand">
        <!-- hand collision primitives: collide with the object (bit 1), drawn by both renderers -->
        <geom contype="1" conaffinity="0" group="0" rgba="0.86 0.68 0.55 1"/>
      </default>
      <default class="hand_visual">
        <geom contype="0" conaffinity="0" group="0" rgba="0.55 0.57 0.62 1"/>
      </default>
  </default>

  <worldbody>
    <light name="key" directional="true" diffuse="0.7 0.7 0.7" pos="-1 -1 4" dir="1 1 -4"/>
    <camera name="fixed" pos="0 -0.7 0.7" quat="0.92388 0.382683 0 0" fovy="45"/>
    <!-- table: an infinite collision plane at z = 0 for the object (bit 2) and a finite box to draw -->
    <geom name="table_plane" type="plane" size="0.45 0.45 0.01" contype="0" conaffinity="2" group="5" rgba="0 0 0 0"/>
    <geom name="table" type="box" size="0.45 0.45 0.025" pos="0 0 -0.025" group="1" rgba="0.62 0.55 0.47 1"/>

    <body name="forearm" pos="0 -0.7 0.2" euler="-1.57 0 3.14">
      <inertial pos="0.001 -0.002 0.29" quat="0.982037 -0.0160006 0 -0.188007" mass="4" diaginertia="0.01 0.01 0.0075"/>
      <joint name="ARTx" pos="0 0 0" axis="1 0 0" type="slide" range="-0.25 0.25" damping="60"/>
      <joint name="ARTy" pos="0 0 0" axis="0 1 0" type="slide" range="0 0.2" damping="60"/>
      <joint name="ARTz" pos="0 0 0" axis="0 0 1" type="slide" range="-0.3 0.5" damping="60"/>
      <joint name="ARRx" pos="0 0 0" axis="1 0 0" range="-.75 .75" damping="20"/>
      <joint name="ARRy" pos="0 0 0" axis="0 1 0" range="-.75 .75" damping="20"/>
      <joint name="ARRz" pos="0 0 0" axis="0 0 1" range="-.75 .75" damping="20"/>
      <geom name="C_forearm1" class="hand_visual" size="0.05 0.033" pos="0 0 0.29" type="capsule" group="4"/>
      <include file="adroit_hand_body.xml"/>
    </body>

    <site name="target" pos="0 0 0.15" size="0.01" rgba="0 1 0 0.25" group="4"/>
    <!-- object slot: the object pipeline adds collision hulls (group 3) and one render mesh (group 1) -->
    <body name="object" pos="0 0 0">
      <freejoint name="object_free"/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="1e-4 1e-4 1e-4"/>
    </body>
  </worldbody>

  <actuator>
    <general name="A_ARTx" joint="ARTx" ctrlrange="-0.25 0.25" biastype="affine" gainprm="500 0 0" biasprm="0 -200 0"/>
    <general name="A_ARTy" joint="ARTy" ctrlrange="0.0 0.2" biastype="affine" gainprm="500 0 0" biasprm="0 -200 0"/>
    <general name="A_ARTz" joint="ARTz" ctrlrange="-0.3 0.5" biastype="affine" gainprm="500 0 0" biasprm="0 -200 0"/>
    <general name="A_ARRx" joint="ARRx" ctrlrange="-.75 .75" biastype="affine" gainprm="500 0 0" biasprm="0 -200 0"/>
    <general name="A_ARRy" joint="ARRy" ctrlrange="-.75 .75" biastype="affine" gainprm="500 0 0" biasprm="0 -200 0"/>
    <general name="A_ARRz" joint="ARRz" ctrlrange="-.75 .75" biastype="affine" gainprm="500 0 0" biasprm="0 -200 0"/>
  </actuator>
  <include file="adroit_hand_actuation.xml"/>
</mujoco>
