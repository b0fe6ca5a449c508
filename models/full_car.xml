<!--
  Full car for ride studies (7-DOF): a sprung body with heave, pitch and roll over four wheels,
  each on its own vertical slide joint. SI units; x forward, y left, z up, road at z = 0.
  Every element is named; corner suffixes fl, fr, rl, rr (front/rear, left/right).

  Body: its frame is at the centre of gravity (CG). Joints, applied in this order:
  body_z (slide, heave), body_pitch (hinge about +y through the CG, nose down positive) and
  body_roll (hinge about +x on the road below the CG: the roll centre at ground level, left
  side up positive). All joints are zero at static equilibrium.

  Forces (per corner i at (x_i, y_i) from the CG):
  * suspension_i  linear spring on the corner's stroke. A fixed tendon over the joints with
                 length z - x_i pitch + y_i roll - z_wheel_i: the body's small-angle vertical
                 displacement at the corner minus the wheel's. Fixed rather than spatial
                 tendons: the springs' energy is then exactly quadratic in the coordinates
                 (the linear 7-DOF ride model, energy exact), see envs/full_car.py;
  * tyre_i       spring that only pushes, on the wheel joint, with a dead band above the
                 static tyre deflection (where the road's input enters, as in models/quarter_car.xml);
  * bump_stop_i, bump_stop_progressive_i  two-stage dead-band springs on the stroke, as the
                 quarter car's;
  * anti_roll_bar_front, anti_roll_bar_rear  a torsion bar as a spring on the left-minus-right
                 stroke difference, track * roll - z_wheel_left + z_wheel_right (heave and pitch
                 cancel); its stiffness is the bar's rate at one wheel with the other held;
  * damper_i     ONE actuator on each suspension tendon: the damper submodel's force enters
                 there (control = minus the rod force, tension positive), as in the quarter car;
  * tyre_damping_i  actuator on each tyre tendon, for the tyre damping in contact.
  Sites: body_cg, driver_seat (the seat model's mount), mount_i (the body's
  suspension mounts, 0.4 m above the hubs), hub_i. Gravity acts in -z.

  The numbers are the full_car preset's (envs/presets/full_car/passenger_car.toml) at static equilibrium
  without dampers: each corner carries the quarter car's 310 kg (models/quarter_car.xml).
  envs/full_car.py rewrites masses, geometry, rates and timestep from a TOML preset through
  mujoco.MjSpec. The file loads as it is and opens in the viewer,
  `python -m mujoco.viewer --mjcf=models/full_car.xml`, where it rests undamped.
-->
<mujoco model="full_car">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81"/>

  <visual>
    <global offwidth="800" offheight="600"/>
  </visual>

  <worldbody>
    <light name="sun" pos="0 -4 4" dir="0 1 -1"/>
    <camera name="side" pos="0 -6 1.0" xyaxes="1 0 0 0 0.15 1"/>
    <camera name="rear" pos="-6 0 1.2" xyaxes="0 -1 0 0.15 0 1"/>

    <geom name="road_surface" type="box" size="2.5 1.2 0.01" pos="0 0 -0.01" rgba="0.35 0.35 0.35 1"
          contype="0" conaffinity="0"/>

    <!-- the sprung body; its frame is at the CG. Heave, then pitch about the CG, then roll
         about the roll axis on the road (the joint's pos is the roll centre) -->
    <body name="body" pos="0 0 0.55">
      <joint name="body_z" type="slide" axis="0 0 1"/>
      <joint name="body_pitch" type="hinge" axis="0 1 0"/>
      <joint name="body_roll" type="hinge" axis="1 0 0" pos="0 0 -0.55"/>
      <inertial pos="0 0 0" mass="1240" diaginertia="450 2260 2710"/>
      <site name="body_cg"/>
      <site name="driver_seat" pos="0.25 0.37 0"/>
      <site name="mount_fl" pos="1.35 0.78 0.1488325"/>
      <site name="mount_fr" pos="1.35 -0.78 0.1488325"/>
      <site name="mount_rl" pos="-1.35 0.77 0.1488325"/>
      <site name="mount_rr" pos="-1.35 -0.77 0.1488325"/>
      <geom name="body_shell" type="box" size="2.0 0.85 0.3" pos="0 0 0.05" rgba="0.2 0.4 0.8 0.6"
            contype="0" conaffinity="0"/>
    </body>

    <body name="wheel_fl" pos="1.35 0.78 0.2988325">
      <joint name="wheel_fl_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="40" diaginertia="1 1 1"/>
      <site name="hub_fl"/>
      <geom name="tyre_fl" type="cylinder" size="0.316 0.1" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"
            contype="0" conaffinity="0"/>
    </body>
    <body name="wheel_fr" pos="1.35 -0.78 0.2988325">
      <joint name="wheel_fr_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="40" diaginertia="1 1 1"/>
      <site name="hub_fr"/>
      <geom name="tyre_fr" type="cylinder" size="0.316 0.1" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"
            contype="0" conaffinity="0"/>
    </body>
    <body name="wheel_rl" pos="-1.35 0.77 0.2988325">
      <joint name="wheel_rl_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="40" diaginertia="1 1 1"/>
      <site name="hub_rl"/>
      <geom name="tyre_rl" type="cylinder" size="0.316 0.1" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"
            contype="0" conaffinity="0"/>
    </body>
    <body name="wheel_rr" pos="-1.35 -0.77 0.2988325">
      <joint name="wheel_rr_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="40" diaginertia="1 1 1"/>
      <site name="hub_rr"/>
      <geom name="tyre_rr" type="cylinder" size="0.316 0.1" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>

  <tendon>
    <!-- per corner: suspension spring, tyre, bump stops (as models/quarter_car.xml), the
         stroke being z - x_i pitch + y_i roll - z_wheel (small-angle corner displacement) -->
    <fixed name="suspension_fl" stiffness="18000" springlength="0.16895">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="-1.35"/>
      <joint joint="body_roll" coef="0.78"/>
      <joint joint="wheel_fl_z" coef="-1"/>
    </fixed>
    <fixed name="tyre_fl" stiffness="200000" springlength="0.0171675 100">
      <joint joint="wheel_fl_z" coef="1"/>
    </fixed>
    <fixed name="bump_stop_fl" stiffness="50000" springlength="-0.06 0.055">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="-1.35"/>
      <joint joint="body_roll" coef="0.78"/>
      <joint joint="wheel_fl_z" coef="-1"/>
    </fixed>
    <fixed name="bump_stop_progressive_fl" stiffness="3000000" springlength="-0.07 0.065">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="-1.35"/>
      <joint joint="body_roll" coef="0.78"/>
      <joint joint="wheel_fl_z" coef="-1"/>
    </fixed>
    <fixed name="suspension_fr" stiffness="18000" springlength="0.16895">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="-1.35"/>
      <joint joint="body_roll" coef="-0.78"/>
      <joint joint="wheel_fr_z" coef="-1"/>
    </fixed>
    <fixed name="tyre_fr" stiffness="200000" springlength="0.0171675 100">
      <joint joint="wheel_fr_z" coef="1"/>
    </fixed>
    <fixed name="bump_stop_fr" stiffness="50000" springlength="-0.06 0.055">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="-1.35"/>
      <joint joint="body_roll" coef="-0.78"/>
      <joint joint="wheel_fr_z" coef="-1"/>
    </fixed>
    <fixed name="bump_stop_progressive_fr" stiffness="3000000" springlength="-0.07 0.065">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="-1.35"/>
      <joint joint="body_roll" coef="-0.78"/>
      <joint joint="wheel_fr_z" coef="-1"/>
    </fixed>
    <fixed name="suspension_rl" stiffness="18000" springlength="0.16895">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="1.35"/>
      <joint joint="body_roll" coef="0.77"/>
      <joint joint="wheel_rl_z" coef="-1"/>
    </fixed>
    <fixed name="tyre_rl" stiffness="200000" springlength="0.0171675 100">
      <joint joint="wheel_rl_z" coef="1"/>
    </fixed>
    <fixed name="bump_stop_rl" stiffness="50000" springlength="-0.06 0.055">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="1.35"/>
      <joint joint="body_roll" coef="0.77"/>
      <joint joint="wheel_rl_z" coef="-1"/>
    </fixed>
    <fixed name="bump_stop_progressive_rl" stiffness="3000000" springlength="-0.07 0.065">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="1.35"/>
      <joint joint="body_roll" coef="0.77"/>
      <joint joint="wheel_rl_z" coef="-1"/>
    </fixed>
    <fixed name="suspension_rr" stiffness="18000" springlength="0.16895">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="1.35"/>
      <joint joint="body_roll" coef="-0.77"/>
      <joint joint="wheel_rr_z" coef="-1"/>
    </fixed>
    <fixed name="tyre_rr" stiffness="200000" springlength="0.0171675 100">
      <joint joint="wheel_rr_z" coef="1"/>
    </fixed>
    <fixed name="bump_stop_rr" stiffness="50000" springlength="-0.06 0.055">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="1.35"/>
      <joint joint="body_roll" coef="-0.77"/>
      <joint joint="wheel_rr_z" coef="-1"/>
    </fixed>
    <fixed name="bump_stop_progressive_rr" stiffness="3000000" springlength="-0.07 0.065">
      <joint joint="body_z" coef="1"/>
      <joint joint="body_pitch" coef="1.35"/>
      <joint joint="body_roll" coef="-0.77"/>
      <joint joint="wheel_rr_z" coef="-1"/>
    </fixed>
    <fixed name="anti_roll_bar_front" stiffness="16000" springlength="0 0">
      <joint joint="body_roll" coef="1.56"/>
      <joint joint="wheel_fl_z" coef="-1"/>
      <joint joint="wheel_fr_z" coef="1"/>
    </fixed>
    <fixed name="anti_roll_bar_rear" stiffness="8000" springlength="0 0">
      <joint joint="body_roll" coef="1.54"/>
      <joint joint="wheel_rl_z" coef="-1"/>
      <joint joint="wheel_rr_z" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="damper_fl" tendon="suspension_fl" gainprm="1" ctrllimited="false"/>
    <general name="tyre_damping_fl" tendon="tyre_fl" gainprm="1" ctrllimited="false"/>
    <general name="damper_fr" tendon="suspension_fr" gainprm="1" ctrllimited="false"/>
    <general name="tyre_damping_fr" tendon="tyre_fr" gainprm="1" ctrllimited="false"/>
    <general name="damper_rl" tendon="suspension_rl" gainprm="1" ctrllimited="false"/>
    <general name="tyre_damping_rl" tendon="tyre_rl" gainprm="1" ctrllimited="false"/>
    <general name="damper_rr" tendon="suspension_rr" gainprm="1" ctrllimited="false"/>
    <general name="tyre_damping_rr" tendon="tyre_rr" gainprm="1" ctrllimited="false"/>
  </actuator>

  <sensor>
    <jointpos name="body_position" joint="body_z"/>
    <jointpos name="body_pitch_angle" joint="body_pitch"/>
    <jointpos name="body_roll_angle" joint="body_roll"/>
    <jointvel name="body_velocity" joint="body_z"/>
    <jointvel name="body_pitch_rate" joint="body_pitch"/>
    <jointvel name="body_roll_rate" joint="body_roll"/>
    <accelerometer name="body_accelerometer" site="body_cg"/>
    <accelerometer name="seat_accelerometer" site="driver_seat"/>
    <jointpos name="wheel_fl_position" joint="wheel_fl_z"/>
    <accelerometer name="wheel_fl_accelerometer" site="hub_fl"/>
    <tendonpos name="stroke_fl" tendon="suspension_fl"/>
    <tendonvel name="stroke_velocity_fl" tendon="suspension_fl"/>
    <actuatorfrc name="damper_fl_actuator_force" actuator="damper_fl"/>
    <jointpos name="wheel_fr_position" joint="wheel_fr_z"/>
    <accelerometer name="wheel_fr_accelerometer" site="hub_fr"/>
    <tendonpos name="stroke_fr" tendon="suspension_fr"/>
    <tendonvel name="stroke_velocity_fr" tendon="suspension_fr"/>
    <actuatorfrc name="damper_fr_actuator_force" actuator="damper_fr"/>
    <jointpos name="wheel_rl_position" joint="wheel_rl_z"/>
    <accelerometer name="wheel_rl_accelerometer" site="hub_rl"/>
    <tendonpos name="stroke_rl" tendon="suspension_rl"/>
    <tendonvel name="stroke_velocity_rl" tendon="suspension_rl"/>
    <actuatorfrc name="damper_rl_actuator_force" actuator="damper_rl"/>
    <jointpos name="wheel_rr_position" joint="wheel_rr_z"/>
    <accelerometer name="wheel_rr_accelerometer" site="hub_rr"/>
    <tendonpos name="stroke_rr" tendon="suspension_rr"/>
    <tendonvel name="stroke_velocity_rr" tendon="suspension_rr"/>
    <actuatorfrc name="damper_rr_actuator_force" actuator="damper_rr"/>
  </sensor>
</mujoco>
