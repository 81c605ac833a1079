<!-- A scooping robot: a torso that the 90 Hz internal controller moves to a 6-D target pose
     (x, y, z, roll, pitch, yaw), a net under it, three balls on a textured floor, and a camera on
     the front of the torso. It stands in for the quadruped of the paper's real-robot experiment.
     Timestep 1/450 s: 5 physics steps per 90 Hz controller tick, 15 per 30 Hz action.
     Names read by the code: joints torso_x torso_y torso_z torso_yaw torso_pitch torso_roll,
     actuators of the same order, bodies torso ball_front ball_right ball_left, site net_center,
     (the net body and its net_lift joint are not read),
     camera front_camera. -->
<mujoco model="scoop">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0022222222222222222" gravity="0 0 -9.81" integrator="Euler"/>
  <size nconmax="200" njmax="600"/>

  <visual>
    <global offwidth="640" offheight="480" fovy="45"/>
    <quality shadowsize="2048" offsamples="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
    <map znear="0.01" zfar="20"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.68 0.82" rgb2="0.95 0.96 0.98"
             width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.42 0.45 0.48" rgb2="0.62 0.64 0.66"
             mark="edge" markrgb="0.9 0.9 0.9" width="512" height="512"/>
    <material name="floor" texture="floor" texrepeat="24 24"/>
    <material name="torso" rgba="0.2 0.22 0.25 1" specular="0.3"/>
    <material name="net" rgba="0.95 0.55 0.1 1" specular="0.2"/>
    <material name="net_floor" rgba="0.85 0.5 0.12 1"/>
    <material name="strut" rgba="0.7 0.7 0.72 1"/>
    <material name="ball_red" rgba="0.9 0.1 0.1 1" specular="0.4"/>
    <material name="ball_blue" rgba="0.1 0.3 0.95 1" specular="0.4"/>
    <material name="ball_green" rgba="0.1 0.75 0.2 1" specular="0.4"/>
    <material name="tape" rgba="0.95 0.95 0.2 1"/>
  </asset>

  <default>
    <geom friction="0.9 0.005 0.0005" solref="0.004 1"/>
    <joint armature="0.01"/>
    <general ctrllimited="true" gaintype="fixed" biastype="affine"/>
    <default class="ball">
      <geom type="sphere" size="0.035" mass="0.06" condim="6" friction="0.8 0.004 0.01"/>
    </default>
    <default class="net">
      <geom type="box" material="net" mass="0.05"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0.5 0 4" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6"
           castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.1" material="floor"/>
    <!-- Yellow tape marks the workspace edge for the operator. -->
    <geom name="tape_front" type="box" pos="1.55 0 0.0005" size="0.01 1.35 0.0005" material="tape" contype="0" conaffinity="0"/>
    <geom name="tape_left" type="box" pos="0.4 1.35 0.0005" size="1.15 0.01 0.0005" material="tape" contype="0" conaffinity="0"/>
    <geom name="tape_right" type="box" pos="0.4 -1.35 0.0005" size="1.15 0.01 0.0005" material="tape" contype="0" conaffinity="0"/>

    <body name="torso" pos="0 0 0">
      <joint name="torso_x" type="slide" axis="1 0 0" range="-0.6 1.4"/>
      <joint name="torso_y" type="slide" axis="0 1 0" range="-1.2 1.2"/>
      <joint name="torso_z" type="slide" axis="0 0 1" range="0.235 0.55"/>
      <joint name="torso_yaw" type="hinge" axis="0 0 1" range="-2.0 2.0"/>
      <joint name="torso_pitch" type="hinge" axis="0 1 0" range="-0.35 0.35"/>
      <joint name="torso_roll" type="hinge" axis="1 0 0" range="-0.3 0.3"/>
      <geom name="torso" type="box" size="0.2 0.12 0.04" material="torso" mass="3"/>
      <geom name="head" type="box" pos="0.19 0 0.035" size="0.025 0.05 0.02" material="torso" mass="0.1"/>
      <camera name="front_camera" pos="0.215 0 0.04" xyaxes="0 -1 0 0.643 0 0.766" fovy="75"/>
      <!-- The net: a basket open to the front, its floor 0.264 m below the torso origin (1 mm above
           the ground when the torso stands at 0.265 m), with a thin lip sloping 6 degrees down in
           front that dips 3 mm below the ground there. Pushed under a ball, the lip lifts it onto
           the slippery floor of the net (the balls' rolling friction keeps them from rolling away).
           Net geoms have priority 1 so that their low friction holds in their contacts.
           The net hangs on a sprung vertical slide (net_lift, 0 to 3 cm up): in the air it rests
           on its lower stop; with the torso lower than 0.265 m the floor pushes it up and it rides
           along the ground, as a scoop pressed onto the floor does, so that the lip stays on the
           ground for torso heights from 0.235 m to 0.265 m. -->
      <body name="net" pos="0 0 0">
        <joint name="net_lift" type="slide" axis="0 0 1" range="0 0.03" stiffness="60" damping="4"/>
        <geom name="net_floor" class="net" pos="0.15 0 -0.262" size="0.15 0.13 0.002" material="net_floor" condim="1" priority="1"/>
        <geom name="net_lip" class="net" pos="0.338 0 -0.265" size="0.0382 0.13 0.001" euler="0 0.105 0" material="net_floor" condim="1" priority="1"/>
        <geom name="net_left" class="net" pos="0.15 0.13 -0.21" size="0.15 0.004 0.05"/>
        <geom name="net_right" class="net" pos="0.15 -0.13 -0.21" size="0.15 0.004 0.05"/>
        <geom name="net_back" class="net" pos="0.0 0 -0.19" size="0.004 0.13 0.07"/>
        <geom name="strut_left" type="capsule" fromto="0 0.12 -0.04 0 0.12 -0.12" size="0.008" material="strut" mass="0.02"/>
        <geom name="strut_right" type="capsule" fromto="0 -0.12 -0.04 0 -0.12 -0.12" size="0.008" material="strut" mass="0.02"/>
      </body>
      <site name="net_center" pos="0.15 0 -0.20" size="0.01" rgba="0 0 0 0"/>
    </body>

    <body name="ball_front" pos="0.85 0 0.035">
      <freejoint name="ball_front"/>
      <geom name="ball_front" class="ball" material="ball_red"/>
    </body>
    <body name="ball_right" pos="0.3 -0.65 0.035">
      <freejoint name="ball_right"/>
      <geom name="ball_right" class="ball" material="ball_blue"/>
    </body>
    <body name="ball_left" pos="0.3 0.65 0.035">
      <freejoint name="ball_left"/>
      <geom name="ball_left" class="ball" material="ball_green"/>
    </body>
  </worldbody>

  <actuator>
    <!-- Joint-space PD: force = kp (ctrl - q) - kv qdot (+ gravity compensation on z, set by the
         code from the torso's mass). ctrlrange = the pose bounds. -->
    <general name="torso_x" joint="torso_x" ctrlrange="-0.6 1.4" gainprm="3000" biasprm="0 -3000 -200" forcerange="-300 300"/>
    <general name="torso_y" joint="torso_y" ctrlrange="-1.2 1.2" gainprm="3000" biasprm="0 -3000 -200" forcerange="-300 300"/>
    <general name="torso_z" joint="torso_z" ctrlrange="0.235 0.55" gainprm="3000" biasprm="0 -3000 -200" forcerange="-300 300"/>
    <general name="torso_yaw" joint="torso_yaw" ctrlrange="-2.0 2.0" gainprm="150" biasprm="0 -150 -7" forcerange="-40 40"/>
    <general name="torso_pitch" joint="torso_pitch" ctrlrange="-0.35 0.35" gainprm="150" biasprm="0 -150 -7" forcerange="-40 40"/>
    <general name="torso_roll" joint="torso_roll" ctrlrange="-0.3 0.3" gainprm="150" biasprm="0 -150 -7" forcerange="-40 40"/>
  </actuator>
</mujoco>
