<!-- PFP benchmark scene: the official SO-101 (obtained at set-up into third_party/so101, meshes
     decimated there) on a table with a cube, a target marker, lights and the overview camera.
     Domain knobs (assets/domains.toml) are applied to this model between episodes. -->
<mujoco model="pfp_so101_pick_place">
  <include file="../third_party/so101/so101_new_calib.xml"/>
  <!-- After the include, so that the decimated meshes are used. -->
  <compiler meshdir="../third_party/so101/meshes"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <visual>
    <global offwidth="640" offheight="640"/>
    <quality offsamples="0" shadowsize="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
    <map znear="0.01" zfar="5"/>
  </visual>

  <asset>
    <material name="table" rgba="0.55 0.45 0.35 1"/>
    <!-- Only the `real` stand-in domain (realism.table_texture) puts this on the table. -->
    <texture name="table_cloth" type="2d" builtin="checker" width="256" height="256"
             rgb1="1 1 1" rgb2="0.9 0.9 0.9" mark="random" random="0.1" markrgb="0.6 0.6 0.6"/>
    <material name="table_textured" texture="table_cloth" texrepeat="9 9" rgba="0.55 0.45 0.35 1"/>
    <material name="cube" rgba="0.85 0.15 0.15 1"/>
    <material name="target" rgba="0.1 0.65 0.2 1"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.2 -0.3 1.0" dir="0 0.3 -1" directional="true" castshadow="false"
           diffuse="0.7 0.7 0.7" specular="0.1 0.1 0.1"/>
    <camera name="overview" mode="fixed" pos="0.62 0 0.55" xyaxes="0 1 0 -0.72 0 0.69" fovy="55"/>
    <geom name="table" type="box" pos="0.15 0 -0.02" size="0.45 0.45 0.02" material="table"
          friction="0.8 0.005 0.0001"/>
    <body name="cube" pos="0.25 0 0.015">
      <freejoint name="cube"/>
      <geom name="cube" type="box" size="0.015 0.015 0.015" mass="0.05" material="cube"
            priority="1" friction="1.0 0.005 0.0001" condim="4"/>
    </body>
    <body name="target" mocap="true" pos="0.25 -0.1 0.0005">
      <geom name="target" type="cylinder" size="0.03 0.0005" material="target"
            contype="0" conaffinity="0"/>
    </body>
    <!-- Distractors of the `real` stand-in domain (realism.distractors): they collide with
         nothing, and wait under the table, out of every camera's sight, in the other domains. -->
    <body name="distractor_0" mocap="true" pos="0.15 0 -0.3">
      <geom name="distractor_0" type="box" size="0.035 0.025 0.012" rgba="0.5 0.5 0.5 1"
            contype="0" conaffinity="0"/>
    </body>
    <body name="distractor_1" mocap="true" pos="0.15 0.05 -0.3">
      <geom name="distractor_1" type="cylinder" size="0.022 0.03" rgba="0.5 0.5 0.5 1"
            contype="0" conaffinity="0"/>
    </body>
    <body name="distractor_2" mocap="true" pos="0.15 -0.05 -0.3">
      <geom name="distractor_2" type="sphere" size="0.02" rgba="0.5 0.5 0.5 1"
            contype="0" conaffinity="0"/>
    </body>
    <body name="distractor_3" mocap="true" pos="0.2 0 -0.3">
      <geom name="distractor_3" type="box" size="0.05 0.008 0.008" rgba="0.5 0.5 0.5 1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>

  <equality>
    <!-- Grasp assist (see sim/README.md): off until the gripper closes on a reachable cube. -->
    <weld name="grasp" body1="gripper" body2="cube" active="false" solref="0.01 1"/>
  </equality>
</mujoco>
