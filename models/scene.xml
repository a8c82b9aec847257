<!-- The world around the quarter bus: light, sky, floor and cameras.

  The road itself is drawn by render/ (it scrolls under the wheel at the bump's
  speed), so nothing here moves. The quality settings are chosen for offscreen
  rendering on a CPU (Mesa llvmpipe), where multisampling doubles the cost of a
  frame and the shadow pass is the largest part of it: no multisampling, a
  1024 shadow map framed around the bus by statistic (bench/bench_render.py).
-->
<mujoco model="quarter_bus_scene">
  <include file="quarter_bus.xml"/>

  <option timestep="0.001" integrator="RK4">
    <flag contact="disable"/>
  </option>

  <!-- extent and center frame the shadow map of the sun around the bus. -->
  <statistic extent="4" center="0 0 0.8"/>

  <visual>
    <headlight diffuse="0.35 0.35 0.35" ambient="0.25 0.25 0.28" specular="0 0 0"/>
    <global offwidth="1280" offheight="720" azimuth="-90" elevation="-10"/>
    <quality shadowsize="1024" offsamples="0"/>
    <map shadowclip="1.5" shadowscale="0.6" haze="0.2"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.72 0.92" rgb2="0.95 0.97 1"
             width="256" height="1536"/>
    <!-- Plain: render/ draws darker bands on it that slide by as the bus drives
         (a texture here would cost more than the whole bus on a CPU renderer). -->
    <material name="ground" rgba="0.42 0.55 0.36 1" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" pos="-3 -4 8" dir="0.3 0.45 -1" directional="true" castshadow="true"
           diffuse="0.75 0.73 0.68" specular="0.2 0.2 0.2"/>
    <geom name="floor" type="plane" size="40 40 10" pos="0 0 -0.3" material="ground"
          contype="0" conaffinity="0"/>
    <camera name="side" pos="0 -5.8 1.5" xyaxes="1 0 0 0 0.16 1" fovy="45"/>
    <camera name="three_quarter" pos="4 -4.5 2.5" xyaxes="0.75 0.66 0 -0.25 0.28 0.93" fovy="45"/>
    <!-- Close to the strut: the spring and the damper fill the frame. -->
    <camera name="suspension" pos="0.2 -2.6 0.9" xyaxes="1 0 0 0 0.05 1" fovy="40"/>
  </worldbody>
</mujoco>
