<!-- A four-wheeled skid-steer robot with a sensor mast, Menagerie style.

Keeps the robot contract of docs/variants.md: body "robot" with free joint "root"; geom
"chassis" (a box: its footprint radius is derived from its corners); site "sensor" on the
mast, 0.5 m above the floor; four velocity actuators, left_front/left_rear take the left
command and right_front/right_rear the right one; camera "follow". Collision geoms have
contype 1 and conaffinity 3 (floor, walls and obstacles); visual geoms are group 2. -->
<mujoco model="four_wheeled">
  <compiler angle="radian"/>

  <default>
    <default class="four_wheeled">
      <geom contype="1" conaffinity="3" friction="1 0.005 0.0001"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0"/>
      </default>
      <default class="collision">
        <geom group="3"/>
      </default>
      <default class="wheel">
        <joint type="hinge" axis="0 1 0" damping="0.01" armature="0.001"/>
        <geom type="cylinder" size="0.1 0.035" euler="1.5707963 0 0" mass="0.25" group="3"
              friction="1.2 0.005 0.0001"/>
      </default>
      <!-- 10 rad/s x 0.1 m wheel radius = 1 m/s top speed, as the two-wheeled robot. -->
      <velocity kv="3" ctrlrange="-10 10" forcelimited="true" forcerange="-0.8 0.8"/>
    </default>
  </default>

  <asset>
    <mesh name="shell" file="meshes/shell.obj"/>
    <material name="chassis4" rgba="0.85 0.45 0.1 1"/>
    <material name="mast" rgba="0.3 0.3 0.3 1"/>
    <material name="tyre" rgba="0.1 0.1 0.1 1"/>
  </asset>

  <worldbody>
    <body name="robot" pos="0 0 0.1" childclass="four_wheeled">
      <freejoint name="root"/>
      <camera name="follow" mode="trackcom" pos="0 -5 4.5" xyaxes="1 0 0 0 0.67 0.74" fovy="60"/>
      <geom name="chassis" class="collision" type="box" size="0.3 0.2 0.08" pos="0 0 0.05" mass="3"/>
      <geom name="chassis_visual" class="visual" type="mesh" mesh="shell" pos="0 0 0.05" material="chassis4"/>
      <geom name="mast" class="collision" type="box" size="0.03 0.03 0.17" pos="-0.1 0 0.35" mass="0.2"/>
      <geom name="mast_visual" class="visual" type="box" size="0.03 0.03 0.17" pos="-0.1 0 0.35" material="mast"/>
      <site name="sensor" pos="-0.1 0 0.4" size="0.04" rgba="1 1 1 1" group="2"/>
      <body name="left_front_wheel" pos="0.15 0.275 0">
        <joint name="left_front_wheel" class="wheel"/>
        <geom name="left_front_wheel" class="wheel"/>
        <geom class="visual" type="cylinder" size="0.1 0.035" euler="1.5707963 0 0" material="tyre"/>
      </body>
      <body name="left_rear_wheel" pos="-0.15 0.275 0">
        <joint name="left_rear_wheel" class="wheel"/>
        <geom name="left_rear_wheel" class="wheel"/>
        <geom class="visual" type="cylinder" size="0.1 0.035" euler="1.5707963 0 0" material="tyre"/>
      </body>
      <body name="right_front_wheel" pos="0.15 -0.275 0">
        <joint name="right_front_wheel" class="wheel"/>
        <geom name="right_front_wheel" class="wheel"/>
        <geom class="visual" type="cylinder" size="0.1 0.035" euler="1.5707963 0 0" material="tyre"/>
      </body>
      <body name="right_rear_wheel" pos="-0.15 -0.275 0">
        <joint name="right_rear_wheel" class="wheel"/>
        <geom name="right_rear_wheel" class="wheel"/>
        <geom class="visual" type="cylinder" size="0.1 0.035" euler="1.5707963 0 0" material="tyre"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left_front" joint="left_front_wheel" class="four_wheeled"/>
    <velocity name="left_rear" joint="left_rear_wheel" class="four_wheeled"/>
    <velocity name="right_front" joint="right_front_wheel" class="four_wheeled"/>
    <velocity name="right_rear" joint="right_rear_wheel" class="four_wheeled"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0.1 1 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
