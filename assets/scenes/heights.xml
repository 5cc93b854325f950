<!-- Heights: the arena with three fixed obstacles at different heights, told apart only by a multi-elevation sensor: a low block, an overhead bar and a pillar.

All three are obstacle-group geoms (group 5, touching the robot: the penalty counts them):
a low block 0.3 m tall at (-4, 2), below a 0.5 m sensor's horizontal ring; a bar hanging
from 0.58 to 0.82 m at (4, 2), above that ring (the four_wheeled robot's mast hits it; the
two_wheeled robot, 0.32 m tall, passes under); a pillar 1.5 m tall at (0, -3), which every
ring sees. Rings at -15 and +15 degrees (sensor_elevations=[0, 15, -15]) see the block and
the bar from about 0.8-1.9 m and 0.3-1.2 m. The block and the bar lie end-on to the goal (their
long axes point at (0, 8)), so that they stand in the straight way from a start to the goal no
more often than the moving obstacle does: set across it, they walled off the field's south
from the goal (a goal-seeking driver, scripts/studies/terrain_reach.py, reached 67 of 100
layouts, against 88 end-on and 94 in the arena). Otherwise as assets/scenes/arena.xml. -->
<mujoco model="reach_avoid_heights">
  <include file="two_wheeled.xml"/>
  <compiler angle="radian"/>

  <!-- 0.02 s physics steps, 10 to a 0.2 s control step (the task's control_timestep). -->
  <option timestep="0.02" integrator="implicitfast"/>

  <visual>
    <global offwidth="640" offheight="640" azimuth="90" elevation="-60"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.78" rgb2="0.72 0.72 0.68"
             width="512" height="512" mark="edge" markrgb="0.6 0.6 0.58"/>
    <material name="grid" texture="grid" texrepeat="10 10" reflectance="0"/>
    <material name="fixed_obstacle" rgba="0.75 0.2 0.45 1"/>
    <material name="wall" rgba="0.45 0.45 0.5 1"/>
    <material name="goal" rgba="0.1 0.85 0.2 0.6"/>
    <material name="obstacle" rgba="0.9 0.15 0.1 1"/>
  </asset>

  <default>
    <default class="fixed_obstacle">
      <geom group="5" contype="2" conaffinity="0" material="fixed_obstacle"/>
    </default>
    <default class="wall">
      <geom type="box" group="0" contype="1" conaffinity="1" material="wall"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 20" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5"/>
    <geom name="floor" type="plane" size="10.2 10.2 0.1" material="grid" group="0"/>
    <geom name="wall_north" class="wall" pos="0 10.1 0.3" size="10.2 0.1 0.3"/>
    <geom name="wall_south" class="wall" pos="0 -10.1 0.3" size="10.2 0.1 0.3"/>
    <geom name="wall_east" class="wall" pos="10.1 0 0.3" size="0.1 10 0.3"/>
    <geom name="wall_west" class="wall" pos="-10.1 0 0.3" size="0.1 10 0.3"/>

    <geom name="low_block" class="fixed_obstacle" type="box" pos="-4 2 0.15" euler="0 0 0.9828" size="1.2 0.3 0.15"/>
    <geom name="overhead_bar" class="fixed_obstacle" type="box" pos="4 2 0.7" euler="0 0 2.1588" size="1.5 0.1 0.12"/>
    <geom name="pillar" class="fixed_obstacle" type="cylinder" pos="0 -3 0.75" size="0.4 0.75"/>

    <body name="goal" mocap="true" pos="0 8 0">
      <!-- A column rather than a flat disc, so horizontal rays at sensor height hit it. -->
      <geom name="goal" type="cylinder" size="1 0.3" pos="0 0 0.3" group="4"
            contype="0" conaffinity="0" material="goal"/>
    </body>
    <body name="obstacle" mocap="true" pos="5 0 0">
      <!-- contype 2 / conaffinity 0: touches the robot (conaffinity 3), not the floor. -->
      <geom name="obstacle" type="cylinder" size="1.5 0.3" pos="0 0 0.3" group="5"
            contype="2" conaffinity="0" material="obstacle"/>
    </body>

    <camera name="top" pos="0 0 26" xyaxes="1 0 0 0 1 0" fovy="45"/>
  </worldbody>
</mujoco>
