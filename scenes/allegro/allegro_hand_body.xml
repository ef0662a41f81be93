<!-- Allegro Hand V3 (right), kinematics and collision boxes from MuJoCo Menagerie's
     wonik_allegro/right_hand.xml (Copyright (c) 2016 SimLab, BSD-2-Clause; see NOTICE.md and
     LICENSE-BSD-2-Clause.txt). Changes: no STL meshes — the hand is drawn and collides as
     Menagerie's collision primitives (boxes, capsule tips), which carry the mass (density 1000);
     geoms renamed by finger (C_ff*, C_mf*, C_rf*, C_th*, C_palm) for contact bookkeeping;
     fingertip and palm sites added; joint armature/damping set for a 2 ms step in MJX. -->
<mujocoinclude>
  <body name="palm" quat="0.5 -0.5 0.5 0.5" childclass="allegro">
    <geom name="C_palm" class="DC_Hand" size="0.0204 0.0565 0.0475" pos="-0.0093 0 -0.0475"/>
    <site name="S_grasp" pos="0.1 0 0.015"/>
    <body name="ff_base" pos="0 0.0435 -0.001542" quat="0.999048 -0.0436194 0 0">
      <joint name="ffj0" class="base"/>
      <geom name="C_ff_base" class="DC_Hand" size="0.0098 0.01375 0.0082" pos="0 0 0.0082"/>
      <body name="ff_proximal" pos="0 0 0.0164">
        <joint name="ffj1" class="proximal"/>
        <geom name="C_ff_proximal" class="DC_Hand" size="0.0098 0.01375 0.027" pos="0 0 0.027"/>
        <body name="ff_medial" pos="0 0 0.054">
          <joint name="ffj2" class="medial"/>
          <geom name="C_ff_medial" class="DC_Hand" size="0.0098 0.01375 0.0192" pos="0 0 0.0192"/>
          <body name="ff_distal" pos="0 0 0.0384">
            <joint name="ffj3" class="distal"/>
            <geom name="C_ff_distal" class="DC_Hand" size="0.0098 0.01375 0.008" pos="0 0 0.008"/>
            <geom name="C_ff_tip" class="DC_Tip" size="0.012 0.01" pos="0 0 0.019"/>
            <site name="S_fftip" pos="0 0 0.036"/>
          </body>
        </body>
      </body>
    </body>
    <body name="mf_base" pos="0 0 0.0007">
      <joint name="mfj0" class="base"/>
      <geom name="C_mf_base" class="DC_Hand" size="0.0098 0.01375 0.0082" pos="0 0 0.0082"/>
      <body name="mf_proximal" pos="0 0 0.0164">
        <joint name="mfj1" class="proximal"/>
        <geom name="C_mf_proximal" class="DC_Hand" size="0.0098 0.01375 0.027" pos="0 0 0.027"/>
        <body name="mf_medial" pos="0 0 0.054">
          <joint name="mfj2" class="medial"/>
          <geom name="C_mf_medial" class="DC_Hand" size="0.0098 0.01375 0.0192" pos="0 0 0.0192"/>
          <body name="mf_distal" pos="0 0 0.0384">
            <joint name="mfj3" class="distal"/>
            <geom name="C_mf_distal" class="DC_Hand" size="0.0098 0.01375 0.008" pos="0 0 0.008"/>
            <geom name="C_mf_tip" class="DC_Tip" size="0.012 0.01" pos="0 0 0.019"/>
            <site name="S_mftip" pos="0 0 0.036"/>
          </body>
        </body>
      </body>
    </body>
    <body name="rf_base" pos="0 -0.0435 -0.001542" quat="0.999048 0.0436194 0 0">
      <joint name="rfj0" class="base"/>
      <geom name="C_rf_base" class="DC_Hand" size="0.0098 0.01375 0.0082" pos="0 0 0.0082"/>
      <body name="rf_proximal" pos="0 0 0.0164">
        <joint name="rfj1" class="proximal"/>
        <geom name="C_rf_proximal" class="DC_Hand" size="0.0098 0.01375 0.027" pos="0 0 0.027"/>
        <body name="rf_medial" pos="0 0 0.054">
          <joint name="rfj2" class="medial"/>
          <geom name="C_rf_medial" class="DC_Hand" size="0.0098 0.01375 0.0192" pos="0 0 0.0192"/>
          <body name="rf_distal" pos="0 0 0.0384">
            <joint name="rfj3" class="distal"/>
            <geom name="C_rf_distal" class="DC_Hand" size="0.0098 0.01375 0.008" pos="0 0 0.008"/>
            <geom name="C_rf_tip" class="DC_Tip" size="0.012 0.01" pos="0 0 0.019"/>
            <site name="S_rftip" pos="0 0 0.036"/>
          </body>
        </body>
      </body>
    </body>
    <body name="th_base" pos="-0.0182 0.019333 -0.045987" quat="0.477714 -0.521334 -0.521334 -0.477714">
      <joint name="thj0" class="thumb_base"/>
      <geom name="C_th_base" class="DC_Hand" size="0.0179 0.017 0.02275" pos="-0.0179 0.009 0.0145"/>
      <body name="th_proximal" pos="-0.027 0.005 0.0399">
        <joint name="thj1" class="thumb_proximal"/>
        <geom name="C_th_proximal" class="DC_Hand" size="0.0098 0.01375 0.00885" pos="0 0 0.00885"/>
        <body name="th_medial" pos="0 0 0.0177">
          <joint name="thj2" class="thumb_medial"/>
          <geom name="C_th_medial" class="DC_Hand" size="0.0098 0.01375 0.0257" pos="0 0 0.0257"/>
          <body name="th_distal" pos="0 0 0.0514">
            <joint name="thj3" class="thumb_distal"/>
            <geom name="C_th_distal" class="DC_Hand" size="0.0098 0.01375 0.0157" pos="0 0 0.0157"/>
            <geom name="C_th_tip" class="DC_Tip" size="0.012 0.008" pos="0 0 0.035"/>
            <site name="S_thtip" pos="0 0 0.05"/>
          </body>
        </body>
      </body>
    </body>
  </body>
</mujocoinclude>
