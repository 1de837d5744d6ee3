<!-- KUKA iiwa14, written by this project from the published kinematic facts (reference facts 1d, 5):
     joint offsets 0.1575/0.2025/0.2045/0.2155/0.1845/0.2155/0.081, flange +0.045, striker rod tip 0.585
     along joint 7's axis with a mallet of radius 0.05. Approximate link masses; inertias from the capsules.
     At q = 0 the arm stands straight up with every body frame aligned with the base (the CasADi chain in
     trikaya_lite/tasks/iiwa_kinematics.py is the same; a test compares them). Generated once by hand. -->
<mujoco model="iiwa14">
  <compiler angle="radian"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <body name="base" pos="0 0 0">
      <geom name="base" type="cylinder" size="0.1 0.05" pos="0 0 0.05" mass="5" rgba="0.3 0.3 0.3 1"/>
        <body name="link1" pos="0 0 0.1575">
            <joint name="joint1" axis="0 0 1" range="-2.967060 2.967060" damping="0.5"/>
            <geom name="link1" type="capsule" fromto="0 0 0 0 0 0.2025" size="0.065" mass="4.0" rgba="0.9 0.5 0.1 1"/>
            <body name="link2" pos="0 0 0.2025">
                <joint name="joint2" axis="0 1 0" range="-2.094395 2.094395" damping="0.5"/>
                <geom name="link2" type="capsule" fromto="0 0 0 0 0 0.2045" size="0.065" mass="4.0" rgba="0.85 0.85 0.85 1"/>
                <body name="link3" pos="0 0 0.2045">
                    <joint name="joint3" axis="0 0 1" range="-2.967060 2.967060" damping="0.5"/>
                    <geom name="link3" type="capsule" fromto="0 0 0 0 0 0.2155" size="0.065" mass="3.0" rgba="0.9 0.5 0.1 1"/>
                    <body name="link4" pos="0 0 0.2155">
                        <joint name="joint4" axis="0 -1 0" range="-2.094395 2.094395" damping="0.5"/>
                        <geom name="link4" type="capsule" fromto="0 0 0 0 0 0.1845" size="0.065" mass="2.7" rgba="0.85 0.85 0.85 1"/>
                        <site name="elbow" size="0.01"/>
                        <body name="link5" pos="0 0 0.1845">
                            <joint name="joint5" axis="0 0 1" range="-2.967060 2.967060" damping="0.5"/>
                            <geom name="link5" type="capsule" fromto="0 0 0 0 0 0.2155" size="0.065" mass="1.7" rgba="0.9 0.5 0.1 1"/>
                            <body name="link6" pos="0 0 0.2155">
                                <joint name="joint6" axis="0 1 0" range="-2.094395 2.094395" damping="0.5"/>
                                <geom name="link6" type="capsule" fromto="0 0 0 0 0 0.081" size="0.065" mass="1.8" rgba="0.85 0.85 0.85 1"/>
                                <body name="link7" pos="0 0 0.081">
                                    <joint name="joint7" axis="0 0 1" range="-3.054326 3.054326" damping="0.5"/>
                                    <geom name="link7" type="capsule" fromto="0 0 0 0 0 0.045" size="0.04" mass="0.3" rgba="0.9 0.5 0.1 1"/>
                                    <site name="wrist" size="0.01"/>
                                    <site name="flange" pos="0 0 0.045" size="0.01"/>
                                    <geom name="rod" type="capsule" fromto="0 0 0.045 0 0 0.5549999999999999" size="0.015" mass="0.2" rgba="0.3 0.3 0.3 1"/>
                                    <geom name="mallet" type="cylinder" pos="0 0 0.5725" size="0.05 0.0125" mass="0.1" rgba="0.8 0.1 0.1 1"/>
                                    <site name="tip" pos="0 0 0.585" size="0.01"/>
                                </body>
                            </body>
                        </body>
                    </body>
                </body>
            </body>
        </body>
    </body>
  </worldbody>
</mujoco>
