<!-- Adroit tendons and hand actuators, from gymnasium-robotics adroit_assets.xml (C) Vikash Kumar, Apache-2.0; user fields removed. -->
<mujocoinclude>
<tendon>
        <fixed name="T_WRJ1r" range="-0.032 0.032">
            <joint joint="WRJ1" coef="0.018" />
        </fixed>
        <fixed name="T_WRJ1l" range="-0.032 0.032">
            <joint joint="WRJ1" coef="-0.018" />
        </fixed>
        <fixed name="T_WRJ0u" range="-0.032 0.032">
            <joint joint="WRJ0" coef="0.018" />
        </fixed>
        <fixed name="T_WRJ0d" range="-0.032 0.032">
            <joint joint="WRJ0" coef="-0.018" />
        </fixed>
        <fixed name="T_FFJ3r" range="-0.018 0.018">
            <joint joint="FFJ3" coef="0.01" />
        </fixed>
        <fixed name="T_FFJ3l" range="-0.018 0.018">
            <joint joint="FFJ3" coef="-0.01" />
        </fixed>
        <fixed name="T_FFJ2u" range="-0.007 0.03">
            <joint joint="FFJ2" coef="0.01" />
        </fixed>
        <fixed name="T_FFJ2d" range="-0.03 0.007">
            <joint joint="FFJ2" coef="-0.01" />
        </fixed>
        <fixed name="T_FFJ1c" range="-0.001 0.001">
            <joint joint="FFJ0" coef="0.00705" />
            <joint joint="FFJ1" coef="-0.00805" />
        </fixed>
        <fixed name="T_FFJ1u" range="-0.007 0.03">
            <joint joint="FFJ0" coef="0.00705" />
            <joint joint="FFJ1" coef="0.00805" />
        </fixed>
        <fixed name="T_FFJ1d" range="-0.03 0.007">
            <joint joint="FFJ0" coef="-0.00705" />
            <joint joint="FFJ1" coef="-0.00805" />
        </fixed>
        <fixed name="T_MFJ3r" range="-0.018 0.018">
            <joint joint="MFJ3" coef="0.01" />
        </fixed>
        <fixed name="T_MFJ3l" range="-0.018 0.018">
            <joint joint="MFJ3" coef="-0.01" />
        </fixed>
        <fixed name="T_MFJ2u" range="-0.007 0.03">
            <joint joint="MFJ2" coef="0.01" />
        </fixed>
        <fixed name="T_MFJ2d" range="-0.03 0.007">
            <joint joint="MFJ2" coef="-0.01" />
        </fixed>
        <fixed name="T_MFJ1c" range="-0.001 0.001">
            <joint joint="MFJ0" coef="0.00705" />
            <joint joint="MFJ1" coef="-0.00805" />
        </fixed>
        <fixed name="T_MFJ1u" range="-0.007 0.03">
            <joint joint="MFJ0" coef="0.00705" />
            <joint joint="MFJ1" coef="0.00805" />
        </fixed>
        <fixed name="T_MFJ1d" range="-0.03 0.007">
            <joint joint="MFJ0" coef="-0.00705" />
            <joint joint="MFJ1" coef="-0.00805" />
        </fixed>
        <fixed name="T_RFJ3r" range="-0.018 0.018">
            <joint joint="RFJ3" coef="0.01" />
        </fixed>
        <fixed name="T_RFJ3l" range="-0.018 0.018">
            <joint joint="RFJ3" coef="-0.01" />
        </fixed>
        <fixed name="T_RFJ2u" range="-0.007 0.03">
            <joint joint="RFJ2" coef="0.01" />
        </fixed>
        <fixed name="T_RFJ2d" range="-0.03 0.007">
            <joint joint="RFJ2" coef="-0.01" />
        </fixed>
        <fixed name="T_RFJ1c" range="-0.001 0.001">
            <joint joint="RFJ0" coef="0.00705" />
            <joint joint="RFJ1" coef="-0.00805" />
        </fixed>
        <fixed name="T_RFJ1u" range="-0.007 0.03">
            <joint joint="RFJ0" coef="0.00705" />
            <joint joint="RFJ1" coef="0.00805" />
        </fixed>
        <fixed name="T_RFJ1d" range="-0.03 0.007">
            <joint joint="RFJ0" coef="-0.00705" />
            <joint joint="RFJ1" coef="-0.00805" />
        </fixed>
        <fixed name="T_LFJ4u" range="-0.007 0.03">
            <joint joint="LFJ4" coef="0.01" />
        </fixed>
        <fixed name="T_LFJ4d" range="-0.03 0.007">
            <joint joint="LFJ4" coef="-0.01" />
        </fixed>
        <fixed name="T_LFJ3r" range="-0.018 0.018">
            <joint joint="LFJ3" coef="0.01" />
        </fixed>
        <fixed name="T_LFJ3l" range="-0.018 0.018">
            <joint joint="LFJ3" coef="-0.01" />
        </fixed>
        <fixed name="T_LFJ2u" range="-0.007 0.03">
            <joint joint="LFJ2" coef="0.01" />
        </fixed>
        <fixed name="T_LFJ2d" range="-0.03 0.007">
            <joint joint="LFJ2" coef="-0.01" />
        </fixed>
        <fixed name="T_LFJ1c" range="-0.001 0.001">
            <joint joint="LFJ0" coef="0.00705" />
            <joint joint="LFJ1" coef="-0.00805" />
        </fixed>
        <fixed name="T_LFJ1u" range="-0.007 0.03">
            <joint joint="LFJ0" coef="0.00705" />
            <joint joint="LFJ1" coef="0.00805" />
        </fixed>
        <fixed name="T_LFJ1d" range="-0.03 0.007">
            <joint joint="LFJ0" coef="-0.00705" />
            <joint joint="LFJ1" coef="-0.00805" />
        </fixed>
        <fixed name="T_THJ4a" range="-0.018 0.018">
            <joint joint="THJ4" coef="0.01636" />
        </fixed>
        <fixed name="T_THJ4c" range="-0.018 0.018">
            <joint joint="THJ4" coef="-0.01636" />
        </fixed>
        <fixed name="T_THJ3u" range="-0.007 0.03">
            <joint joint="THJ3" coef="0.01" />
        </fixed>
        <fixed name="T_THJ3d" range="-0.03 0.007">
            <joint joint="THJ3" coef="-0.01" />
        </fixed>
        <fixed name="T_THJ2u" range="-0.018 0.018">
            <joint joint="THJ2" coef="0.011" />
        </fixed>
        <fixed name="T_THJ2d" range="-0.018 0.018">
            <joint joint="THJ2" coef="-0.011" />
        </fixed>
        <fixed name="T_THJ1r" range="-0.018 0.018">
            <joint joint="THJ1" coef="0.011" />
        </fixed>
        <fixed name="T_THJ1l" range="-0.018 0.018">
            <joint joint="THJ1" coef="-0.011" />
        </fixed>
        <fixed name="T_THJ0r" range="-0.03 0.007">
            <joint joint="THJ0" coef="0.009" />
        </fixed>
        <fixed name="T_THJ0l" range="-0.007 0.03">
            <joint joint="THJ0" coef="-0.009" />
        </fixed>
    </tendon>

<actuator>
        <general name="A_WRJ1" joint="WRJ1" ctrlrange="-0.524 0.175" biastype="affine" gainprm="10 0 0" biasprm="0 -10 0" />
        <general name="A_WRJ0" joint="WRJ0" ctrlrange="-0.79 0.61" biastype="affine" gainprm="10 0 0" biasprm="0 -10 0" />
        <general name="A_FFJ3" joint="FFJ3" ctrlrange="-0.44 0.44" biastype="affine" biasprm="0 -1 0" />
        <general name="A_FFJ2" joint="FFJ2" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_FFJ1" joint="FFJ1" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_FFJ0" joint="FFJ0" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_MFJ3" joint="MFJ3" ctrlrange="-0.44 0.44" biastype="affine" biasprm="0 -1 0" />
        <general name="A_MFJ2" joint="MFJ2" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_MFJ1" joint="MFJ1" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_MFJ0" joint="MFJ0" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_RFJ3" joint="RFJ3" ctrlrange="-0.44 0.44" biastype="affine" biasprm="0 -1 0" />
        <general name="A_RFJ2" joint="RFJ2" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_RFJ1" joint="RFJ1" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_RFJ0" joint="RFJ0" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_LFJ4" joint="LFJ4" ctrlrange="0 0.7" biastype="affine" biasprm="0 -1 0" />
        <general name="A_LFJ3" joint="LFJ3" ctrlrange="-0.44 0.44" biastype="affine" biasprm="0 -1 0" />
        <general name="A_LFJ2" joint="LFJ2" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_LFJ1" joint="LFJ1" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_LFJ0" joint="LFJ0" ctrlrange="0 1.6" biastype="affine" biasprm="0 -1 0" />
        <general name="A_THJ4" joint="THJ4" biastype="affine" biasprm="0 -1 0" />
        <general name="A_THJ3" joint="THJ3" ctrlrange="0 1.3" biastype="affine" biasprm="0 -1 0" />
        <general name="A_THJ2" joint="THJ2" ctrlrange="-0.26 0.26" biastype="affine" biasprm="0 -1 0" />
        <general name="A_THJ1" joint="THJ1" ctrlrange="-0.52 0.52" biastype="affine" biasprm="0 -1 0" />
        <general name="A_THJ0" joint="THJ0" ctrlrange="-1.571 0" biastype="affine" biasprm="0 -1 0" />
    </actuator>
</mujocoinclude>
