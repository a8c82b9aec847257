<!-- The world around the half and the full bus: options, light, sky, floor and cameras.

  The bus itself is built by models/bus.py with MjSpec: the body, and one copy of
  models/quarter_bus.xml's wheel station attached per corner. Nothing here moves;
  the quality settings follow models/scene.xml (offscreen rendering on a CPU).
  The cameras are a starting point for render/ (side; three-quarter rear, which
  shows roll), framed for a 12 m body.
-->
<mujoco model="bus_scene">
  <compiler angle="radian" inertiafromgeom="false"/>

  <option timestep="0.001" integrator="RK4">
    <flag contact="disable"/>
  </option>

  <!-- extent and center frame the shadow map of the sun around the bus. -->
  <statistic extent="14" center="0 0 1.5"/>

  <visual>
    <headlight diffuse="0.35 0.35 0.35" ambient="0.25 0.25 0.28" specular="0 0 0"/>
    <global offwidth="1280" offheight="720" azimuth="-90" elevation="-10"/>
    <quality shadowsize="1024" offsamples="0"/>
    <map shadowclip="1.5" shadowscale="0.6" haze="0.2"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.72 0.92" rgb2="0.95 0.97 1"
             width="256" height="1536"/>
    <material name="ground" rgba="0.42 0.55 0.36 1" reflectance="0"/>
  </asset>

  <worldbody>
    <!-- From the cameras' side (+y), so that the side they see is lit (render/). -->
    <light name="sun" pos="-6 10 14" dir="0.3 -0.45 -1" directional="true" castshadow="true"
           diffuse="0.75 0.73 0.68" specular="0.2 0.2 0.2"/>
    <geom name="floor" type="plane" size="80 80 10" pos="0 0 -0.3" material="ground"
          contype="0" conaffinity="0"/>
    <!-- Framed by render/ for a 12 m body, on the left (+y), the side of the pothole's track:
         side looks at (0, 0, 0.35), the front (+x) to the left of the picture; three_quarter, from
         behind on the left, looks at (-1, -0.5, -0.7): the rear face, the left wheels and the road
         beside the bus. -->
    <camera name="side" pos="0 12 1.9" xyaxes="-1 0 0 0 -0.1281 0.9918" fovy="45"/>
    <camera name="three_quarter" pos="-9.5 8 4.6" xyaxes="-0.7071 -0.7071 0 0.2853 -0.2853 0.9150" fovy="45"/>
  </worldbody>
</mujoco>
