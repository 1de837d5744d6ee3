<!-- Planar air hockey (thesis Sections 5.4-5.5; reference facts §1b/1c), world frame = table frame:
     origin at the table's centre, x towards the opponent's goal. Numbers must match
     trikaya_lite/tasks/planar_hockey.py:HockeyModel (tests/test_planar_hockey.py checks them).

     Arm: 3 hinge joints about z, base at (-1.51, 0), links 0.5 / 0.4 / 0.4 m as uniform rods of
     3 / 2.4 / 2.4 kg, no joint damping, no joint limits (the limits are the task's constraints,
     measured, never enforced by the engine). Driven by inverse dynamics, tau = M(q) q_ddot + bias.
     Mallet: a sphere of radius 0.05 centred at the end of link 3, in the puck's plane z = 0.
     Puck: slide x, slide y and hinge z joints; mass 0.01 kg, disc inertia m r^2 / 2; a sphere of
     radius 0.03165 for contacts (centres in one plane, so sphere contacts are circle contacts).
     Rims: boxes whose inner faces lie at x = +-0.98 and y = +-0.51, goal openings |y| < 0.25.
     Gravity is off: the table carries the puck; its friction is applied by the adapter
     (apply_table_friction), the same code as in pymunk.

     Contacts are explicit pairs only (puck-mallet, puck-rims; the arm never touches the rims, as
     in the reference). Restitution is set by the pair's solref in MuJoCo's direct form
     "-stiffness -damping": an undamped contact spring bounces elastically and the damping sets
     the restitution. Values calibrated against the pymunk restitution (docs/planar_hockey.md). -->
<mujoco model="planar_hockey">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.004" gravity="0 0 0" integrator="RK4" cone="pyramidal"/>
  <visual>
    <global offwidth="960" offheight="960"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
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
    <material name="link" rgba="0.33 0.43 0.48 1"/>
  </asset>
  <worldbody>
    <light pos="-0.3 0 4" dir="0 0 -1" directional="true" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
    <camera name="top" pos="-0.27 0 3.4" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="table" type="box" size="0.98 0.51 0.005" pos="0 0 -0.04" material="table"/>
    <geom name="centre_line" type="box" size="0.004 0.51 0.001" pos="0 0 -0.034" rgba="0.69 0.77 0.83 1"/>
    <geom name="goal_far" type="box" size="0.01 0.25 0.002" pos="0.99 0 -0.034" rgba="0.17 0.63 0.17 1"/>
    <geom name="goal_own" type="box" size="0.01 0.25 0.002" pos="-0.99 0 -0.034" rgba="1 0.5 0.05 1"/>
    <!-- long side rims, inner faces at y = +-0.51 -->
    <geom name="rim_side_left" class="rim" size="1.02 0.02 0.02" pos="0 0.53 0"/>
    <geom name="rim_side_right" class="rim" size="1.02 0.02 0.02" pos="0 -0.53 0"/>
    <!-- end rims beside the goals, inner faces at x = +-0.98, spanning 0.25 <= |y| <= 0.51 -->
    <geom name="rim_far_left" class="rim" size="0.02 0.13 0.02" pos="1.0 0.38 0"/>
    <geom name="rim_far_right" class="rim" size="0.02 0.13 0.02" pos="1.0 -0.38 0"/>
    <geom name="rim_own_left" class="rim" size="0.02 0.13 0.02" pos="-1.0 0.38 0"/>
    <geom name="rim_own_right" class="rim" size="0.02 0.13 0.02" pos="-1.0 -0.38 0"/>

    <body name="link1" pos="-1.51 0 0">
      <joint name="q1" type="hinge" axis="0 0 1"/>
      <inertial pos="0.25 0 0" mass="3" diaginertia="0.0005 0.0625 0.0625"/>
      <geom type="capsule" fromto="0 0 0.06 0.5 0 0.06" size="0.025" material="link"/>
      <geom type="cylinder" size="0.04 0.03" pos="0 0 0.06" rgba="0.15 0.2 0.22 1"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="q2" type="hinge" axis="0 0 1"/>
        <inertial pos="0.2 0 0" mass="2.4" diaginertia="0.0004 0.032 0.032"/>
        <geom type="capsule" fromto="0 0 0.06 0.4 0 0.06" size="0.022" material="link"/>
        <geom type="cylinder" size="0.032 0.028" pos="0 0 0.06" rgba="0.15 0.2 0.22 1"/>
        <body name="link3" pos="0.4 0 0">
          <joint name="q3" type="hinge" axis="0 0 1"/>
          <inertial pos="0.2 0 0" mass="2.4" diaginertia="0.0004 0.032 0.032"/>
          <geom type="capsule" fromto="0 0 0.06 0.4 0 0.06" size="0.02" material="link"/>
          <geom type="cylinder" size="0.03 0.026" pos="0 0 0.06" rgba="0.15 0.2 0.22 1"/>
          <geom name="mallet_visual" type="cylinder" size="0.05 0.015" pos="0.4 0 0" rgba="0.84 0.15 0.16 1"/>
          <geom name="mallet" class="collision" type="sphere" size="0.05" pos="0.4 0 0"/>
          <site name="ee" pos="0.4 0 0" size="0.005"/>
        </body>
      </body>
    </body>

    <body name="puck" pos="0 0 0">
      <joint name="puck_x" type="slide" axis="1 0 0"/>
      <joint name="puck_y" type="slide" axis="0 1 0"/>
      <joint name="puck_yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="2.5043e-06 2.5043e-06 5.0086e-06"/>
      <geom name="puck_visual" type="cylinder" size="0.03165 0.008" rgba="0.05 0.05 0.05 1"/>
      <geom name="puck_mark" type="box" size="0.012 0.003 0.0005" pos="0.015 0 0.0085" rgba="1 1 1 1"/>
      <geom name="puck" class="collision" type="sphere" size="0.03165"/>
    </body>
  </worldbody>
  <contact>
    <!-- friction: 5 values (slide, slide, torsion, roll, roll); condim 3 uses the first two -->
    <pair name="puck_mallet" geom1="puck" geom2="mallet" condim="3" friction="1 1 0 0 0" solref="-20000 -0.0001" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_side_left" geom1="puck" geom2="rim_side_left" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -14" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_side_right" geom1="puck" geom2="rim_side_right" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -14" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_far_left" geom1="puck" geom2="rim_far_left" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -2" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_far_right" geom1="puck" geom2="rim_far_right" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -2" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_own_left" geom1="puck" geom2="rim_own_left" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -2" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
    <pair name="puck_own_right" geom1="puck" geom2="rim_own_right" condim="3" friction="0.1293 0.1293 0 0 0" solref="-20000 -2" solreffriction="-20000 -200" solimp="0.99 0.99 0.001 0.5 2"/>
  </contact>
</mujoco>
