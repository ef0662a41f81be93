<!-- Allegro grasp-and-relocate scene for interrep-mjx: the Allegro hand (allegro_hand_body.xml,
     from MuJoCo Menagerie, BSD-2-Clause) on a 6-DoF floating mount (3 world-aligned slides, then
     3 hinges about the wrist, like Adroit's ARTx..ARRz), 22 position actuators (6 arm + 16 hand),
     with the same table, camera and object slot as scenes/adroit/adroit_grasp.xml. -->
<mujoco model="interrep_allegro_grasp">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002"/>
  <visual>
    <global offwidth="640" offheight="640"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
  </visual>
  <default>
    <joint limited="true" armature="0.001" damping="0.05"/>
    <geom friction="1 0.5 0.01" margin="0" contype="0" conaffinity="0"/>
    <site size="0.005 0 0" rgba="0.4 0.9 0.4 0" group="4"/>
    <default class="DC_Hand">
      <!-- hand collision primitives: collide with the object (bit 1), drawn by both renderers -->
      <geom type="box" contype="1" conaffinity="0" group="0" density="1000" rgba="0.2 0.2 0.22 1"/>
    </default>
    <default class="DC_Tip">
      <geom type="capsule" contype="1" conaffinity="0" group="0" density="1000" rgba="0.9 0.9 0.9 1"/>
    </default>
    <default class="allegro">
      <joint axis="0 1 0" damping="0.3" armature="0.005"/>
      <position kp="6"/>
      <default class="base">
        <joint axis="0 0 1" range="-0.47 0.47"/>
        <position ctrlrange="-0.47 0.47"/>
      </default>
      <default class="proximal">
        <joint range="-0.196 1.61"/>
        <position ctrlrange="-0.196 1.61"/>
      </default>
      <default class="medial">
        <joint range="-0.174 1.709"/>
        <position ctrlrange="-0.174 1.709"/>
      </default>
      <default class="distal">
        <joint range="-0.227 1.618"/>
        <position ctrlrange="-0.227 1.618"/>
      </default>
      <default class="thumb_base">
        <joint axis="-1 0 0" range="0.263 1.396"/>
        <position ctrlrange="0.263 1.396"/>
      </default>
      <default class="thumb_proximal">
        <joint axis="0 0 1" range="-0.105 1.163"/>
        <position ctrlrange="-0.105 1.163"/>
      </default>
      <default class="thumb_medial">
        <joint range="-0.189 1.644"/>
        <position ctrlrange="-0.189 1.644"/>
      </default>
      <default class="thumb_distal">
        <joint range="-0.162 1.719"/>
        <position ctrlrange="-0.162 1.719"/>
      </default>
    </default>
    <default class="arm_slide">
      <joint type="slide" damping="80"/>
      <position kp="2000"/>
    </default>
    <default class="arm_hinge">
      <joint type="hinge" damping="2" range="-0.75 0.75"/>
      <position kp="50" ctrlrange="-0.75 0.75"/>
    </default>
  </default>

  <worldbody>
    <light name="key" directional="true" diffuse="0.7 0.7 0.7" pos="-1 -1 4" dir="1 1 -4"/>
    <camera name="fixed" pos="0 -0.7 0.7" quat="0.92388 0.382683 0 0" fovy="45"/>
    <geom name="table_plane" type="plane" size="0.45 0.45 0.01" contype="0" conaffinity="2" group="5" rgba="0 0 0 0"/>
    <geom name="table" type="box" size="0.45 0.45 0.025" pos="0 0 -0.025" group="1" rgba="0.62 0.55 0.47 1"/>

    <body name="forearm" pos="0 -0.02 0.2">
      <inertial pos="0 0 0" mass="0.5" diaginertia="1e-3 1e-3 1e-3"/>
      <joint name="ARTx" class="arm_slide" axis="1 0 0" range="-0.2 0.2"/>
      <joint name="ARTy" class="arm_slide" axis="0 1 0" range="-0.2 0.2"/>
      <joint name="ARTz" class="arm_slide" axis="0 0 1" range="-0.25 0.3"/>
      <joint name="ARRx" class="arm_hinge" axis="1 0 0"/>
      <joint name="ARRy" class="arm_hinge" axis="0 1 0"/>
      <joint name="ARRz" class="arm_hinge" axis="0 0 1"/>
      <geom name="C_forearm" type="capsule" size="0.02 0.03" pos="0 -0.13 0" quat="0.7071 0.7071 0 0" group="4"/>
      <include file="allegro_hand_body.xml"/>
    </body>

    <site name="target" pos="0 0 0.15" size="0.01" rgba="0 1 0 0.25" group="4"/>
    <body name="object" pos="0 0 0">
      <freejoint name="object_free"/>
      <inertial pos="0 0 0" mass="0.03" diaginertia="1e-5 1e-5 1e-5"/>
    </body>
  </worldbody>

  <contact>
    <exclude body1="palm" body2="ff_base"/>
    <exclude body1="palm" body2="mf_base"/>
    <exclude body1="palm" body2="rf_base"/>
    <exclude body1="palm" body2="th_base"/>
    <exclude body1="palm" body2="th_proximal"/>
  </contact>

  <actuator>
    <position name="A_ARTx" joint="ARTx" class="arm_slide" ctrlrange="-0.2 0.2"/>
    <position name="A_ARTy" joint="ARTy" class="arm_slide" ctrlrange="-0.2 0.2"/>
    <position name="A_ARTz" joint="ARTz" class="arm_slide" ctrlrange="-0.25 0.3"/>
    <position name="A_ARRx" joint="ARRx" class="arm_hinge"/>
    <position name="A_ARRy" joint="ARRy" class="arm_hinge"/>
    <position name="A_ARRz" joint="ARRz" class="arm_hinge"/>
    <position name="ffa0" joint="ffj0" class="base"/>
    <position name="ffa1" joint="ffj1" class="proximal"/>
    <position name="ffa2" joint="ffj2" class="medial"/>
    <position name="ffa3" joint="ffj3" class="distal"/>
    <position name="mfa0" joint="mfj0" class="base"/>
    <position name="mfa1" joint="mfj1" class="proximal"/>
    <position name="mfa2" joint="mfj2" class="medial"/>
    <position name="mfa3" joint="mfj3" class="distal"/>
    <position name="rfa0" joint="rfj0" class="base"/>
    <position name="rfa1" joint="rfj1" class="proximal"/>
    <position name="rfa2" joint="rfj2" class="medial"/>
    <position name="rfa3" joint="rfj3" class="distal"/>
    <position name="tha0" joint="thj0" class="thumb_base"/>
    <position name="tha1" joint="thj1" class="thumb_proximal"/>
    <position name="tha2" joint="thj2" class="thumb_medial"/>
    <position name="tha3" joint="thj3" class="thumb_distal"/>
  </actuator>
</mujoco>
