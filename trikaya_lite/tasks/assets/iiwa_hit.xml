<!-- IIWA Hit scene (thesis Section 5.6, Table 5.11; reference facts §1d): the air-hockey table and puck of the
     planar tasks in 3-D, with a frame where the iiwa14 is attached. World frame = table frame: origin at the
     table's centre on its surface (z = 0), x towards the opponent's goal. Numbers must match
     trikaya_lite/tasks/planar_hockey.py:HockeyModel and trikaya_lite/tasks/iiwa_hit.py:IiwaHitModel
     (tests/test_iiwa_hit.py checks them).

     Composed in Python (trikaya_lite/tasks/physics/mujoco_iiwa.py, MjSpec): assets/iiwa14.xml is attached at the
     frame "robot_base" = (-1.51, 0, -0.1) with the prefix "iiwa/"; its rigid mallet geom is replaced by a
     "striker" body on a universal joint (two hinges) at the rod tip, which carries the mallet. The pair
     "puck_mallet" below refers to that body's contact sphere "iiwa/mallet".

     Puck: slide x, y, z and hinge z joints (it can be lifted off the table but cannot tilt), mass 0.01 kg,
     disc inertia, gravity on. The table is the lower limit of puck_z at 0 (a frictionless unilateral constraint,
     solreflimit 5 ms); the table friction is applied by the adapter (apply_table_friction), the same code as in
     pymunk. Its contact sphere "puck" (radius 0.03165, centre 0.00245 above the table, half the puck's thickness
     0.0049) touches the mallet's contact sphere (radius 0.05, centred at the same height while the mallet is on
     the table) and the rims: sphere centres in one plane give circle contacts, as in the planar scene.

     Contacts are explicit pairs only (puck-mallet, puck-rims); the arm touches nothing, as in the reference
     (robot-table and robot-rim collisions disabled). The rims' solref values are the planar scene's, calibrated
     against the pymunk restitution (docs/planar_hockey.md); the mallet's damping is 1 instead of 1e-4, for the
     stiffer tracking of this arm (re-measured in docs/iiwa_hit.md). Integrator RK4 at 1/500 s (Table 5.3). -->
<mujoco model="iiwa_hit">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="RK4" cone="pyramidal"/>
  <visual>
    <global offwidth="960" offheight="960"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>
  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="rim">
      <geom type="box" rgba="0.22 0.28 0.31 1"/>
    </default>
    <default class="collision">
      <geom group="3" rgba="1 1 1 0.2"/>
    </default>
  </default>
  <asset>
    <material name="table" rgba="0.75 0.86 0.93 1"/>
    <material name="frame" rgba="0.55 0.6 0.63 1"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.93 0.95 0.97" rgb2="0.62 0.68 0.74" width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.82 0.83 0.84" rgb2="0.76 0.77 0.78" width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light pos="-0.3 0 3" dir="0 0 -1" directional="true" diffuse="0.35 0.35 0.35" specular="0 0 0" castshadow="false"/>
    <light pos="-2.2 -1.2 2.6" dir="0.8 0.45 -1" diffuse="0.3 0.3 0.3" specular="0.1 0.1 0.1"/>
    <!-- Fig. 5.1(d): the arm from behind and above, looking down the table -->
    <camera name="view" pos="-2.7 -1.25 1.25" xyaxes="0.486 -0.874 0 0.369 0.205 0.906" fovy="42"/>
    <camera name="top" pos="-0.27 0 3.4" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="floor" type="plane" size="4 3 0.05" pos="0 0 -0.8" material="floor"/>
    <!-- the playing surface: a plane for the puck's contacts, a box underneath for the picture -->
    <geom name="table" type="plane" size="0.98 0.51 0.01" material="table"/>
    <geom name="table_body" type="box" size="1.02 0.55 0.04" pos="0 0 -0.0405" material="frame"/>
    <geom name="centre_line" type="box" size="0.004 0.51 0.0005" pos="0 0 0.0005" rgba="0.69 0.77 0.83 1"/>
    <geom name="goal_far" type="box" size="0.01 0.25 0.001" pos="0.99 0 0.001" rgba="0.17 0.63 0.17 1"/>
    <geom name="goal_own" type="box" size="0.01 0.25 0.001" pos="-0.99 0 0.001" rgba="1 0.5 0.05 1"/>
    <!-- long side rims, inner faces at y = +-0.51 -->
    <geom name="rim_side_left" class="rim" size="1.02 0.02 0.02" pos="0 0.53 0.02"/>
    <geom name="rim_side_right" class="rim" size="1.02 0.02 0.02" pos="0 -0.53 0.02"/>
    <!-- end rims beside the goals, inner faces at x = +-0.98, spanning 0.25 <= |y| <= 0.51 -->
    <geom name="rim_far_left" class="rim" size="0.02 0.13 0.02" pos="1.0 0.38 0.02"/>
    <geom name="rim_far_right" class="rim" size="0.02 0.13 0.02" pos="1.0 -0.38 0.02"/>
    <geom name="rim_own_left" class="rim" size="0.02 0.13 0.02" pos="-1.0 0.38 0.02"/>
    <geom name="rim_own_right" class="rim" size="0.02 0.13 0.02" pos="-1.0 -0.38 0.02"/>
    <!-- the robot's pedestal (visual); the iiwa14 is attached at robot_base -->
    <geom name="pedestal" type="box" size="0.16 0.16 0.35" pos="-1.51 0 -0.45" material="frame"/>
    <geom name="table_leg_own" type="box" size="0.06 0.4 0.36" pos="-0.85 0 -0.44" material="frame"/>
    <geom name="table_leg_far" type="box" size="0.06 0.4 0.36" pos="0.85 0 -0.44" material="frame"/>
    <frame name="robot_base" pos="-1.51 0 -0.1"/>

    <body name="puck" pos="0 0 0.00245">
      <joint name="puck_x" type="slide" axis="1 0 0"/>
      <joint name="puck_y" type="slide" axis="0 1 0"/>
      <joint name="puck_z" type="slide" axis="0 0 1" range="0 10" solreflimit="0.005 1"/>
      <joint name="puck_yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="2.5043e-06 2.5043e-06 5.0086e-06"/>
      <geom name="puck_visual" type="cylinder" size="0.03165 0.00245" rgba="0.05 0.05 0.05 1"/>
      <geom name="puck_mark" type="box" size="0.012 0.003 0.0003" pos="0.015 0 0.0025" rgba="1 1 1 1"/>
      <geom name="puck" class="collision" type="sphere" size="0.03165"/>
    </body>
  </worldbody>
  <contact>
    <!-- friction: 5 values (slide, slide, torsion, roll, roll); condim 3 uses the first two -->
    <pair name="puck_mallet" geom1="puck" geom2="iiwa/mallet" condim="3" friction="1 1 0 0 0" solref="-20000 -1" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_side_left" geom1="puck" geom2="rim_side_left" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -14" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_side_right" geom1="puck" geom2="rim_side_right" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -14" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_far_left" geom1="puck" geom2="rim_far_left" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -2" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_far_right" geom1="puck" geom2="rim_far_right" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -2" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_own_left" geom1="puck" geom2="rim_own_left" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -2" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_own_right" geom1="puck" geom2="rim_own_right" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -2" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
  </contact>
</mujoco>
