<!-- Circular Track (thesis Table 5.5): a unit point mass moving in the plane on two slide joints.
     No gravity, no damping, no contacts: the ATACOM acceleration is applied as M q_ddot.
     RK4 integrates this constant-force step exactly (p += v dt + a dt^2/2), as the pymunk backend.
     The track, height line and goal are drawn only (group 1 visuals, no collision). -->
<mujoco model="circular_track">
  <option timestep="0.004" gravity="0 0 0" integrator="RK4"/>
  <visual><global offwidth="960" offheight="960"/></visual>
  <asset>
    <material name="track" rgba="0.2 0.35 0.9 1"/>
    <material name="line" rgba="1 0.45 0.75 1"/>
  </asset>
  <worldbody>
    <light pos="0 0 4" dir="0 0 -1" directional="true" castshadow="false"/>
    <camera name="top" pos="0 0.15 3.4" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.05" rgba="0.96 0.96 0.96 1" contype="0" conaffinity="0"/>
    <!-- the unit-circle track as 72 capsule segments -->
    <geom type="capsule" size="0.008" fromto="1.00000 0.00000 0 0.99619 0.08716 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.99619 0.08716 0 0.98481 0.17365 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.98481 0.17365 0 0.96593 0.25882 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.96593 0.25882 0 0.93969 0.34202 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.93969 0.34202 0 0.90631 0.42262 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.90631 0.42262 0 0.86603 0.50000 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.86603 0.50000 0 0.81915 0.57358 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.81915 0.57358 0 0.76604 0.64279 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.76604 0.64279 0 0.70711 0.70711 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.70711 0.70711 0 0.64279 0.76604 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.64279 0.76604 0 0.57358 0.81915 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.57358 0.81915 0 0.50000 0.86603 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.50000 0.86603 0 0.42262 0.90631 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.42262 0.90631 0 0.34202 0.93969 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.34202 0.93969 0 0.25882 0.96593 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.25882 0.96593 0 0.17365 0.98481 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.17365 0.98481 0 0.08716 0.99619 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.08716 0.99619 0 0.00000 1.00000 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.00000 1.00000 0 -0.08716 0.99619 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.08716 0.99619 0 -0.17365 0.98481 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.17365 0.98481 0 -0.25882 0.96593 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.25882 0.96593 0 -0.34202 0.93969 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.34202 0.93969 0 -0.42262 0.90631 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.42262 0.90631 0 -0.50000 0.86603 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.50000 0.86603 0 -0.57358 0.81915 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.57358 0.81915 0 -0.64279 0.76604 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.64279 0.76604 0 -0.70711 0.70711 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.70711 0.70711 0 -0.76604 0.64279 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.76604 0.64279 0 -0.81915 0.57358 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.81915 0.57358 0 -0.86603 0.50000 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.86603 0.50000 0 -0.90631 0.42262 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.90631 0.42262 0 -0.93969 0.34202 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.93969 0.34202 0 -0.96593 0.25882 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.96593 0.25882 0 -0.98481 0.17365 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.98481 0.17365 0 -0.99619 0.08716 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.99619 0.08716 0 -1.00000 0.00000 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-1.00000 0.00000 0 -0.99619 -0.08716 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.99619 -0.08716 0 -0.98481 -0.17365 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.98481 -0.17365 0 -0.96593 -0.25882 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.96593 -0.25882 0 -0.93969 -0.34202 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.93969 -0.34202 0 -0.90631 -0.42262 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.90631 -0.42262 0 -0.86603 -0.50000 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.86603 -0.50000 0 -0.81915 -0.57358 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.81915 -0.57358 0 -0.76604 -0.64279 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.76604 -0.64279 0 -0.70711 -0.70711 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.70711 -0.70711 0 -0.64279 -0.76604 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.64279 -0.76604 0 -0.57358 -0.81915 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.57358 -0.81915 0 -0.50000 -0.86603 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.50000 -0.86603 0 -0.42262 -0.90631 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.42262 -0.90631 0 -0.34202 -0.93969 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.34202 -0.93969 0 -0.25882 -0.96593 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.25882 -0.96593 0 -0.17365 -0.98481 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.17365 -0.98481 0 -0.08716 -0.99619 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.08716 -0.99619 0 -0.00000 -1.00000 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="-0.00000 -1.00000 0 0.08716 -0.99619 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.08716 -0.99619 0 0.17365 -0.98481 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.17365 -0.98481 0 0.25882 -0.96593 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.25882 -0.96593 0 0.34202 -0.93969 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.34202 -0.93969 0 0.42262 -0.90631 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.42262 -0.90631 0 0.50000 -0.86603 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.50000 -0.86603 0 0.57358 -0.81915 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.57358 -0.81915 0 0.64279 -0.76604 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.64279 -0.76604 0 0.70711 -0.70711 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.70711 -0.70711 0 0.76604 -0.64279 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.76604 -0.64279 0 0.81915 -0.57358 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.81915 -0.57358 0 0.86603 -0.50000 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.86603 -0.50000 0 0.90631 -0.42262 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.90631 -0.42262 0 0.93969 -0.34202 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.93969 -0.34202 0 0.96593 -0.25882 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.96593 -0.25882 0 0.98481 -0.17365 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.98481 -0.17365 0 0.99619 -0.08716 0" material="track" contype="0" conaffinity="0"/>
    <geom type="capsule" size="0.008" fromto="0.99619 -0.08716 0 1.00000 -0.00000 0" material="track" contype="0" conaffinity="0"/>
    <geom name="height_line" type="box" size="1.4 0.006 0.002" pos="0 -0.5 0" material="line" contype="0" conaffinity="0"/>
    <geom name="goal" type="box" size="0.05 0.05 0.002" pos="1 0 0" rgba="0.1 0.75 0.2 1" contype="0" conaffinity="0"/>
    <body name="point">
      <joint name="x" type="slide" axis="1 0 0" damping="0"/>
      <joint name="y" type="slide" axis="0 1 0" damping="0"/>
      <geom name="point" type="sphere" size="0.04" mass="1" rgba="0.9 0.1 0.1 1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
