<mujocoinclude>
    <body name="wrist" pos="0 0 0.396">
        <inertial pos="0.003 0 0.016" quat="0.504234 0.49623 0.49523 0.504234" mass="0.3" diaginertia="0.001 0.001 0.001" />
        <joint name="WRJ1" pos="0 0 0" axis="0 1 0" range="-0.524 0.175" armature="0.005" damping="0.5" />
        <geom name="C_wrist" class="DC_Hand" size="0.015 0.01" quat="0.707107 0.707107 0 0" type="capsule" />
        <body name="palm" pos="0 0 0.034">
            <inertial pos="0.006 0 0.036" quat="0.715833 0.0439898 0.0749825 0.692839" mass="0.3" diaginertia="0.001 0.001 0.001" />
            <joint name="WRJ0" pos="0 0 0" axis="1 0 0" range="-0.785 0.611" armature="0.005" damping="0.5" />
            <geom name="C_palm0" class="DC_Hand" size="0.032 0.0111 0.049" pos="0.011 0 0.038" type="box" />
            <geom name="C_palm1" class="DC_Hand" size="0.011 0.0111 0.025" pos="-0.032 0 0.014" type="box" />
            <site name="S_grasp"  type="sphere" rgba="0 0 0 0" size="0.01" pos=".007 -.05 0.07" quat="0.0087 -0.6 -0.0034 -0.81  " />
            <body name="ffknuckle" pos="0.033 0 0.095">
                <inertial pos="0 0 0" quat="0.520062 0.854102 0.00600072 -0.00300036" mass="0.008" diaginertia="1e-05 1e-05 1e-05" />
                <joint name="FFJ3" pos="0 0 0" axis="0 1 0" range="-0.436 0.436" />
                <body name="ffproximal" pos="0 0 0">
                    <inertial pos="0 0 0.023" quat="0.707095 -0.00400054 0.00400054 0.707095" mass="0.014" diaginertia="1e-05 1e-05 1e-05" />
                    <joint name="FFJ2" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                    <geom name="C_ffproximal" class="DC_Hand" size="0.01 0.0225" pos="0 0 0.0225" type="capsule" />
                    <body name="ffmiddle" pos="0 0 0.045">
                        <inertial pos="0 0 0.011" quat="0.707107 0 0 0.707107" mass="0.012" diaginertia="1e-05 1e-05 1e-05" />
                        <joint name="FFJ1" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                        <geom name="C_ffmiddle" class="DC_Hand" size="0.00805 0.0125" pos="0 0 0.0125" type="capsule" />
                        <body name="ffdistal" pos="0 0 0.025">
                            <inertial pos="0 0 0.015" quat="0.7071 -0.00300043 0.00300043 0.7071" mass="0.01" diaginertia="1e-05 1e-05 1e-05" />
                            <joint name="FFJ0" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                            <geom name="C_ffdistal" class="DC_Hand" size="0.00705 0.012" pos="0 0 0.012" type="capsule" condim="4" />
                            <site name="S_fftip" pos="0 0 0.026" group="3" />
                        </body>
                    </body>
                </body>
            </body>
            <body name="mfknuckle" pos="0.011 0 0.099">
                <inertial pos="0 0 0" quat="0.520062 0.854102 0.00600072 -0.00300036" mass="0.008" diaginertia="1e-05 1e-05 1e-05" />
                <joint name="MFJ3" pos="0 0 0" axis="0 1 0" range="-0.436 0.436" />
                <body name="mfproximal" pos="0 0 0">
                    <inertial pos="0 0 0.023" quat="0.707095 -0.00400054 0.00400054 0.707095" mass="0.014" diaginertia="1e-05 1e-05 1e-05" />
                    <joint name="MFJ2" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                    <geom name="C_mfproximal" class="DC_Hand" size="0.01 0.0225" pos="0 0 0.0225" type="capsule" />
                    <body name="mfmiddle" pos="0 0 0.045">
                        <inertial pos="0 0 0.012" quat="0.707107 0 0 0.707107" mass="0.012" diaginertia="1e-05 1e-05 1e-05" />
                        <joint name="MFJ1" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                        <geom name="C_mfmiddle" class="DC_Hand" size="0.00805 0.0125" pos="0 0 0.0125" type="capsule" />
                        <body name="mfdistal" pos="0 0 0.025">
                            <inertial pos="0 0 0.015" quat="0.7071 -0.00300043 0.00300043 0.7071" mass="0.01" diaginertia="1e-05 1e-05 1e-05" />
                            <joint name="MFJ0" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                            <geom name="C_mfdistal" class="DC_Hand" size="0.00705 0.012" pos="0 0 0.012" type="capsule" condim="4" />
                            <site name="S_mftip" pos="0 0 0.026" group="3" />
                        </body>
                    </body>
                </body>
            </body>
            <body name="rfknuckle" pos="-0.011 0 0.095">
                <inertial pos="0 0 0" quat="0.520062 0.854102 0.00600072 -0.00300036" mass="0.008" diaginertia="1e-05 1e-05 1e-05" />
                <joint name="RFJ3" pos="0 0 0" axis="0 1 0" range="-0.436 0.436" />
                <body name="rfproximal" pos="0 0 0">
                    <inertial pos="0 0 0.023" quat="0.707095 -0.00400054 0.00400054 0.707095" mass="0.014" diaginertia="1e-05 1e-05 1e-05" />
                    <joint name="RFJ2" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                    <geom name="C_rfproximal" class="DC_Hand" size="0.01 0.0225" pos="0 0 0.0225" type="capsule" />
                    <body name="rfmiddle" pos="0 0 0.045">
                        <inertial pos="0 0 0.012" quat="0.707107 0 0 0.707107" mass="0.012" diaginertia="1e-05 1e-05 1e-05" />
                        <joint name="RFJ1" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                        <geom name="C_rfmiddle" class="DC_Hand" size="0.00805 0.0125" pos="0 0 0.0125" type="capsule" />
                        <body name="rfdistal" pos="0 0 0.025">
                            <inertial pos="0 0 0.015" quat="0.7071 -0.00300043 0.00300043 0.7071" mass="0.01" diaginertia="1e-05 1e-05 1e-05" />
                            <joint name="RFJ0" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                            <geom name="C_rfdistal" class="DC_Hand" size="0.00705 0.012" pos="0 0 0.012" type="capsule" condim="4" />
                            <site name="S_rftip" pos="0 0 0.026" group="3" />
                        </body>
                    </body>
                </body>
            </body>
            <body name="lfmetacarpal" pos="-0.017 0 0.044">
                <inertial pos="-0.014 0.001 0.014" quat="0.709167 -0.0920216 -0.0630148 0.696164" mass="0.075" diaginertia="1e-05 1e-05 1e-05" />
                <joint name="LFJ4" pos="0 0 0" axis="0.570977 0 0.820966" range="0 0.698" />
                <geom name="C_lfmetacarpal" class="DC_Hand" size="0.0095 0.0111 0.025" pos="-0.0165 0 0.01" type="box" />
                <body name="lfknuckle" pos="-0.017 0 0.044">
                    <inertial pos="0 0 0" quat="0.520062 0.854102 0.00600072 -0.00300036" mass="0.008" diaginertia="1e-05 1e-05 1e-05" />
                    <joint name="LFJ3" pos="0 0 0" axis="0 1 0" range="-0.436 0.436" />
                    <body name="lfproximal" pos="0 0 0">
                        <inertial pos="0 0 0.023" quat="0.707095 -0.00400054 0.00400054 0.707095" mass="0.014" diaginertia="1e-05 1e-05 1e-05" />
                        <joint name="LFJ2" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                        <geom name="C_lfproximal" class="DC_Hand" size="0.01 0.0225" pos="0 0 0.0225" type="capsule" />
                        <body name="lfmiddle" pos="0 0 0.045">
                            <inertial pos="0 0 0.012" quat="0.707107 0 0 0.707107" mass="0.012" diaginertia="1e-05 1e-05 1e-05" />
                            <joint name="LFJ1" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                            <geom name="C_lfmiddle" class="DC_Hand" size="0.00805 0.0125" pos="0 0 0.0125" type="capsule" />
                            <body name="lfdistal" pos="0 0 0.025">
                                <inertial pos="0 0 0.015" quat="0.7071 -0.00300043 0.00300043 0.7071" mass="0.01" diaginertia="1e-05 1e-05 1e-05" />
                                <joint name="LFJ0" pos="0 0 0" axis="1 0 0" range="0 1.571" />
                                <geom name="C_lfdistal" class="DC_Hand" size="0.00705 0.012" pos="0 0 0.012" type="capsule" condim="4" />
                                <site name="S_lftip" pos="0 0 0.026" group="3" />
                            </body>
                        </body>
                    </body>
                </body>
            </body>
            <body name="thbase" pos="0.034 -0.009 0.029" quat="0.923956 0 0.382499 0">
                <inertial pos="0 0 0" mass="0.01" diaginertia="1e-05 1e-05 1e-05" />
                <joint name="THJ4" pos="0 0 0" axis="0 0 -1" range="-1.047 1.047" />
                <body name="thproximal" pos="0 0 0">
                    <inertial pos="0 0 0.017" quat="0.981604 0 0.000999597 0.190923" mass="0.016" diaginertia="1e-05 1e-05 1e-05" />
                    <joint name="THJ3" pos="0 0 0" axis="1 0 0" range="0 1.309" />
                    <geom name="C_thproximal" class="DC_Hand" size="0.013 0.019" pos="0 0 0.019" type="capsule" />
                    <body name="thhub" pos="0 0 0.038">
                        <inertial pos="0 0 0" mass="0.002" diaginertia="1e-05 1e-05 1e-05" />
                        <joint name="THJ2" pos="0 0 0" axis="1 0 0" range="-0.262 0.262" />
                        <body name="thmiddle" pos="0 0 0">
                            <inertial pos="0 0 0.016" quat="0.999971 -0.000999971 -0.00699979 0.00299991" mass="0.016" diaginertia="1e-05 1e-05 1e-05" />
                            <joint name="THJ1" pos="0 0 0" axis="0 1 0" range="-0.524 0.524" />
                            <geom name="C_thmiddle" class="DC_Hand" size="0.011 0.016" pos="0 0 0.016" type="capsule" />
                            <body name="thdistal" pos="0 0 0.032">
                                <inertial pos="0 0 0.016" quat="0.99887 -0.00499935 -0.0469939 0.00499935" mass="0.016" diaginertia="1e-05 1e-05 1e-05" />
                                <joint name="THJ0" pos="0 0 0" axis="0 1 0" range="-1.571 0" />
                                <geom name="C_thdistal" class="DC_Hand" size="0.00918 0.013" pos="0 0 0.013" type="capsule" condim="4" />
                                <site name="S_thtip" pos="0 0 0.0275" group="3" />
                            </body>
                        </body>
                    </body>
                </body>
            </body>
        </body>
    </body>
</mujocoinclude>
