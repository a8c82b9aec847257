<!--
  Quarter bus of S. Yildirim, "Vibration control of suspension systems using a
  proposed neural network", J. Sound and Vibration 277 (2004), Fig. 1 and Table 1.

  Three bodies on vertical slide joints, each measured from its rest position:
    road_plate  W   the road under the tyre, moved kinematically by the task
    wheel       Y2  the suspension (unsprung) mass m2
    bus_body    Y1  the bus body (sprung) mass m1
  Fixed tendons are exact linear combinations of the joint coordinates, so the
  spring-damper forces are exactly those of Appendix A:
    suspension  = Y1 - Y2   stiffness k1, damping c1, active force F
    tyre        = Y2 - W    stiffness k2, damping c2
  Gravity acts; each spring's rest length is preloaded by its static load
  (set by models/quarter_bus.py from the masses), so that the motion about the
  rest state obeys Appendix A exactly and the rest state does not move.
  Units: SI (kg, N/m, N s/m, m, s).
-->
<mujoco model="quarter_bus">
  <compiler angle="radian" inertiafromgeom="false"/>

  <default>
    <default class="vertical_slide">
      <joint type="slide" axis="0 0 1" limited="false" damping="0" armature="0"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>

  <asset>
    <material name="body_paint" rgba="0.85 0.55 0.1 1"/>
    <material name="rubber" rgba="0.08 0.08 0.08 1"/>
    <material name="hub" rgba="0.6 0.6 0.62 1"/>
    <material name="asphalt" rgba="0.25 0.25 0.27 1"/>
    <!-- Drawing only (no mass, no contact): strut parts and windows. -->
    <material name="steel" rgba="0.55 0.57 0.6 1" specular="0.6" shininess="0.6"/>
    <material name="chrome" rgba="0.85 0.86 0.88 1" specular="0.9" shininess="0.9"/>
    <material name="damper_body" rgba="0.15 0.2 0.3 1" specular="0.4"/>
    <material name="glass" rgba="0.12 0.18 0.25 1" specular="0.8" shininess="0.8"/>
  </asset>

  <worldbody>
    <!-- The road is rigid and only moves as the profile says: its mass is so large
         that the tyre force cannot move it (1e8 kg: under 1e-12 m in a step), and
         gravcomp cancels its weight. The task resets its position and velocity to
         the profile at the start of every physics step and drives it (road_drive)
         so that it meets the profile again at the step's end. -->
    <body name="road_plate" pos="0 0 0" gravcomp="1">
      <joint name="road_heave" class="vertical_slide"/>
      <inertial pos="0 0 0" mass="1e8" diaginertia="1e8 1e8 1e8"/>
      <geom name="road_surface" class="visual" type="box" size="1.5 0.6 0.05"
            pos="0 0 -0.05" material="asphalt"/>
    </body>

    <!-- Suspension (wheel) mass m2 = 320 kg (Table 1). -->
    <body name="wheel" pos="0 0 0.5">
      <joint name="wheel_heave" class="vertical_slide"/>
      <inertial pos="0 0 0" mass="320" diaginertia="40 80 40"/>
      <geom name="tyre_geom" class="visual" type="cylinder" size="0.5 0.16"
            euler="1.5707963 0 0" material="rubber"/>
      <geom name="hub_geom" class="visual" type="cylinder" size="0.25 0.17"
            euler="1.5707963 0 0" material="hub"/>
      <site name="wheel_imu" pos="0 0 0" size="0.03"/>
      <site name="tyre_contact" pos="0 0 -0.5" size="0.03"/>
      <site name="suspension_lower" pos="0 0 0.25" size="0.03"/>
      <!-- Drawing only: the strut stands in front of the tyre (-y, towards the side
           camera), spring k1 behind x < 0 and damper c1 at x > 0, on an axle beam. -->
      <geom name="axle_stub" class="visual" type="cylinder" size="0.05"
            fromto="0 -0.16 0  0 -0.33 0" material="steel"/>
      <geom name="axle_beam" class="visual" type="box" size="0.3 0.03 0.035"
            pos="0 -0.33 0" material="steel"/>
      <geom name="damper_tube" class="visual" type="cylinder" size="0.055"
            fromto="0.2 -0.33 0.03  0.2 -0.33 0.45" material="damper_body"/>
      <site name="spring_lower" pos="-0.2 -0.33 0.035" size="0.02" group="4"/>
      <site name="damper_lower" pos="0.2 -0.33 0.035" size="0.02" group="4"/>
    </body>

    <!-- Bus body (sprung) mass m1 = 2500 kg (Table 1), a quarter of the bus. -->
    <body name="bus_body" pos="0 0 1.6">
      <joint name="body_heave" class="vertical_slide"/>
      <inertial pos="0 0 0" mass="2500" diaginertia="600 900 600"/>
      <geom name="body_shell" class="visual" type="box" size="1.2 0.5 0.35"
            material="body_paint"/>
      <site name="body_imu" pos="0 0 0" size="0.03"/>
      <site name="suspension_upper" pos="0 0 -0.35" size="0.03"/>
      <!-- Drawing only: windows, the strut's upper mount and the damper rod, which
           slides into the tube on the wheel as the suspension deflects. -->
      <geom name="window_band" class="visual" type="box" size="1.05 0.005 0.13"
            pos="0 -0.5 0.12" material="glass"/>
      <geom name="strut_mount" class="visual" type="box" size="0.3 0.04 0.025"
            pos="0 -0.33 -0.375" material="steel"/>
      <geom name="damper_rod" class="visual" type="cylinder" size="0.022"
            fromto="0.2 -0.33 -0.4  0.2 -0.33 -0.95" material="chrome"/>
      <site name="spring_upper" pos="-0.2 -0.33 -0.4" size="0.02" group="4"/>
      <site name="damper_upper" pos="0.2 -0.33 -0.4" size="0.02" group="4"/>
    </body>
  </worldbody>

  <tendon>
    <!-- Suspension spring k1 = 80 000 N/m and damper c1 = 350 N s/m (Table 1). -->
    <fixed name="suspension" stiffness="80000" damping="350">
      <joint joint="body_heave" coef="1"/>
      <joint joint="wheel_heave" coef="-1"/>
    </fixed>
    <!-- Wheel and tyre spring k2 = 500 000 N/m and damper c2 = 15 020 N s/m (Table 1). -->
    <fixed name="tyre" stiffness="500000" damping="15020">
      <joint joint="wheel_heave" coef="1"/>
      <joint joint="road_heave" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- Active force F between body and wheel: +F on the body, -F on the wheel
         (Appendix A). Unlimited here; the task bounds it by the configured limit. -->
    <motor name="active_force" tendon="suspension" gear="1"/>
    <!-- Drives the road plate: ctrl is its acceleration in m/s^2 (gear = its mass). -->
    <motor name="road_drive" joint="road_heave" gear="1e8"/>
  </actuator>

  <sensor>
    <tendonpos name="suspension_deflection" tendon="suspension"/>
    <tendonvel name="suspension_velocity" tendon="suspension"/>
    <tendonpos name="tyre_deflection" tendon="tyre"/>
    <accelerometer name="body_accelerometer" site="body_imu"/>
    <velocimeter name="body_velocimeter" site="body_imu"/>
    <accelerometer name="wheel_accelerometer" site="wheel_imu"/>
    <velocimeter name="wheel_velocimeter" site="wheel_imu"/>
  </sensor>

  <keyframe>
    <!-- Rest state: every coordinate is a deviation from static equilibrium. -->
    <key name="rest" qpos="0 0 0" qvel="0 0 0" ctrl="0 0"/>
  </keyframe>
</mujoco>
