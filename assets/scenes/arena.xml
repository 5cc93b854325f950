<!-- The reach-avoid arena of Shibata & Goto (RLDM 2017): a 20 x 20 field centred at the
origin, walls at +-10, a goal disc of radius 1 at (0, 8) and an obstacle of radius 1.5.
The robot comes from the included file (see its header for the robot contract).

Geom groups: 0 floor, walls and the visual backdrop around them, 2/3 robot visual/collision, 4 goal (seen only by the goal
sensor), 5 obstacle (seen only by the obstacle sensor). Renderers must enable groups 4 and 5.
Goal and obstacle are mocap bodies, so the task places them each episode without joints. -->
<mujoco model="reach_avoid">
  <include file="two_wheeled.xml"/>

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
    <material name="backdrop" rgba="0.2 0.22 0.2 1" specular="0" shininess="0"/>
    <material name="wall" rgba="0.45 0.45 0.5 1"/>
    <material name="goal" rgba="0.1 0.85 0.2 0.6"/>
    <material name="obstacle" rgba="0.9 0.15 0.1 1"/>
  </asset>

  <default>
    <default class="wall">
      <geom type="box" group="0" contype="1" conaffinity="1" material="wall"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 20" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5"/>
    <geom name="floor" type="plane" size="10.2 10.2 0.1" material="grid" group="0"/>
    <!-- Visual only: dark ground beyond the walls, so oblique views show the arena's edge
         against ground instead of black space (no contacts, not in the sensors' groups). -->
    <geom name="backdrop" type="plane" size="60 60 1" pos="0 0 -0.02" material="backdrop"
          group="0" contype="0" conaffinity="0"/>
    <geom name="wall_north" class="wall" pos="0 10.1 0.3" size="10.2 0.1 0.3"/>
    <geom name="wall_south" class="wall" pos="0 -10.1 0.3" size="10.2 0.1 0.3"/>
    <geom name="wall_east" class="wall" pos="10.1 0 0.3" size="0.1 10 0.3"/>
    <geom name="wall_west" class="wall" pos="-10.1 0 0.3" size="0.1 10 0.3"/>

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
