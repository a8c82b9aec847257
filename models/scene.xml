<!-- The world around the quarter bus: light, floor and cameras. -->
<mujoco model="quarter_bus_scene">
  <include file="quarter_bus.xml"/>

  <option timestep="0.001" integrator="RK4">
    <flag contact="disable"/>
  </option>

  <visual>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture name="ground_checker" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.35 0.4 0.35" rgb2="0.28 0.33 0.28"/>
    <material name="ground" texture="ground_checker" texrepeat="8 8" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="2 -3 6" dir="-0.3 0.5 -1" directional="true" castshadow="true"/>
    <geom name="floor" type="plane" size="20 20 0.1" pos="0 0 -0.3" material="ground"
          contype="0" conaffinity="0"/>
    <camera name="side" pos="0 -6 1.0" xyaxes="1 0 0 0 0.2 1" fovy="45"/>
    <camera name="three_quarter" pos="4 -4.5 2.5" xyaxes="0.75 0.66 0 -0.25 0.28 0.93" fovy="45"/>
  </worldbody>
</mujoco>
