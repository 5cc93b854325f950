<!-- Terrain: the arena with a plateau 0.3 m high around the goal, reached by 15 degree slopes
from every side (a mound), and a 10 degree ridge across the south-west.

Keeps the scene contract of docs/variants.md (one <include>, the robot slot; mocap bodies goal
and obstacle; goal in group 4, obstacles in group 5). Terrain geoms are group 0, class
"terrain": the robot is spawned on their surface (a downward ray) and they are no obstacle
(no penalty), only ground. The goal stands on the plateau; the obstacle stands wherever it is
placed. Sensor rays see through terrain (each sensor sees only its group). -->
<mujoco model="reach_avoid_terrain">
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
    <material name="terrain" rgba="0.62 0.55 0.42 1"/>
    <material name="wall" rgba="0.45 0.45 0.5 1"/>
    <material name="goal" rgba="0.1 0.85 0.2 0.6"/>
    <material name="obstacle" rgba="0.9 0.15 0.1 1"/>
    <!-- The plateau and its slopes as one convex mound (a truncated pyramid): top x -3..3,
         y 5.5..10.2 (under the north wall) at 0.3 m; every side falls at 15 degrees to the
         floor, 1.12 m out. Reachable from every direction: three ramps (boxes) left two
         corners where a 0.3 m step stopped a robot heading straight for the goal (a scripted
         goal-seeking driver stuck there on 4 of 30 layouts, scripts/studies/terrain_reach.py). -->
    <mesh name="mound"
          vertex="-3.0000 -2.2500 0.3   3.0000 -2.2500 0.3   3.0000 2.4500 0.3   -3.0000 2.4500 0.3
                  -4.1196 -3.3696 0     4.1196 -3.3696 0     4.1196 3.5696 0     -4.1196 3.5696 0"/>
  </asset>

  <default>
    <default class="terrain">
      <geom type="box" group="0" contype="1" conaffinity="1" material="terrain" friction="1 0.005 0.0001"/>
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

    <geom name="mound" class="terrain" type="mesh" mesh="mound" pos="0 7.75 0"/>
    <geom name="ridge_north" class="terrain" pos="-5.0000 -3.5833 0.0258" size="2.5000 0.4419 0.0500" euler="-0.1745329 0.0000000 0.0000000"/>
    <geom name="ridge_south" class="terrain" pos="-5.0000 -4.4167 0.0258" size="2.5000 0.4419 0.0500" euler="0.1745329 0.0000000 0.0000000"/>

    <body name="goal" mocap="true" pos="0 8 0">
      <!-- A column rather than a flat disc, so horizontal rays at sensor height hit it; 1.2 m
           tall (the arena's: 0.6 m), so that the sensor's ring, pitched up 15 degrees on a
           ramp, still sees it from the ramp's foot (over 0.6 m it passed above it for the
           7 steps of a climb; over 1 m, four_wheeled's on the side ramps, 5 steps). -->
      <geom name="goal" type="cylinder" size="1 0.6" pos="0 0 0.6" group="4"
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
