<!-- Drawer-opening task parts for interrep-mjx (our own layout, modelled on MetaWorld's
     drawer-open task): a cabinet, a drawer on a slide joint, and the handle slot. envs/drawer.py
     attaches the cabinet body (names prefixed "drawer/") to a hand scene (scenes/<hand>/<hand>_grasp.xml) in place of the
     free object body; the object pipeline fills the "handle" body with its hulls,
     so the handle is "the object" for contacts, rewards, the renderer's segmentation and InterRep.
     Cabinet and drawer are drawn (group 1) but do not collide: only the handle does. -->
<mujoco model="drawer">
  <worldbody>
    <body name="cabinet" pos="0 0.33 0">
      <geom name="cabinet" type="box" size="0.16 0.14 0.12" pos="0 0 0.12" group="1" contype="0"
            conaffinity="0" rgba="0.45 0.33 0.22 1"/>
      <body name="drawer" pos="0 -0.14 0.14">
        <joint name="slide" type="slide" axis="0 1 0" range="-0.16 0" damping="4" armature="0.05"/>
        <inertial pos="0 0.1 0" mass="0.5" diaginertia="0.003 0.002 0.003"/>
        <geom name="drawer" type="box" size="0.13 0.11 0.07" pos="0 0.1 0" group="1" contype="0"
              conaffinity="0" rgba="0.66 0.52 0.36 1"/>
        <!-- handle slot: the handle asset's frame has its base on z = 0 and is centred in x, y -->
        <body name="handle" pos="0 -0.03375 -0.0075"/>
      </body>
    </body>
  </worldbody>
</mujoco>
