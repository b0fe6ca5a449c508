<!--
  Quarter car for ride studies: a sprung body and a wheel on vertical slide joints over a
  road that moves kinematically. SI units. Every element is named.

  Forces (all along the vertical):
  * suspension   linear spring between body and wheel: a fixed tendon whose length is the
                 suspension's extension from the design position (body_z - wheel_z), with
                 the spring's free extension as its spring length;
  * tyre         linear spring between road and wheel hub that can only push: a fixed tendon
                 on the wheel joint whose spring has a dead band above its lower spring
                 length, so it is zero once the wheel lifts. The road is the spring's input:
                 that lower length is the hub's height at which the tyre touches the road,
                 free radius minus design hub height plus the road's height under the tyre,
                 which the simulator sets each physics step (a spatial tendon from a moving
                 road body to the hub gives the same force and costs MuJoCo about a quarter
                 more of its step, the road body included);
  * bump stops   compression and rebound stops at the travel limits, two stages each
                 (progressive), alike at both ends: one dead-band spring per stage on a fixed
                 tendon like the suspension's, pushing back below its compression contact and
                 above its rebound contact (MuJoCo's viewer draws none of these tendons);
  * damper       ONE actuator on the suspension tendon: the simulator sets its control to
                 minus the damper's rod force each physics step (a tendon actuator pushes the
                 tendon's ends apart for a positive control; the damper's force is tension
                 positive). This is the one place the damper force enters the model;
  * tyre_damping actuator on the tyre tendon: the simulator applies the small tyre damping
                 while the tyre is in contact (MuJoCo has no contact-only damping).
  The road body is for the eye only (a mocap body the simulator moves with the road; no
  force acts through it). Gravity acts in -z.

  The numbers below are the passenger-car preset's, with the bodies at static equilibrium
  without a damper; envs/vehicle.py rewrites masses, rates, travel and timestep from a TOML
  preset through mujoco.MjSpec and places the bodies at equilibrium with the damper's gas
  force. The file loads as it is (mujoco.MjModel.from_xml_path) and opens in the viewer,
  `python -m mujoco.viewer --mjcf=models/quarter_car.xml`, where it rests undamped; the
  preset-built model with its damper opens with `mujoco.viewer.launch(QuarterCar().model)`.
-->
<mujoco model="quarter_car">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81"/>

  <visual>
    <global offwidth="800" offheight="600"/>
  </visual>

  <worldbody>
    <light name="sun" pos="0 -2 3" dir="0 1 -1"/>
    <camera name="side" pos="0 -3 0.6" xyaxes="1 0 0 0 0.2 1"/>

    <body name="road" mocap="true" pos="0 0 0">
      <geom name="road_surface" type="box" size="0.6 0.4 0.01" pos="0 0 -0.01" rgba="0.35 0.35 0.35 1"
            contype="0" conaffinity="0"/>
    </body>

    <body name="wheel" pos="0 0 0.2988325">
      <joint name="wheel_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="40" diaginertia="1 1 1"/>
      <geom name="wheel_tyre" type="cylinder" size="0.316 0.1" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"
            contype="0" conaffinity="0"/>
    </body>

    <body name="body" pos="0 0 0.6988325">
      <joint name="body_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="310" diaginertia="10 10 10"/>
      <geom name="body_shell" type="box" size="0.5 0.35 0.1" pos="0 0 0.1" rgba="0.2 0.4 0.8 1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>

  <tendon>
    <!-- fixed tendons: length = body_z - wheel_z, the suspension's extension from the design
         position (exact for vertical slide joints, and cheaper for MuJoCo than a spatial
         tendon between two sites: about a fifth less of MuJoCo's step) -->
    <fixed name="suspension" stiffness="18000" springlength="0.16895">
      <joint joint="body_z" coef="1"/>
      <joint joint="wheel_z" coef="-1"/>
    </fixed>
    <!-- tyre: length = wheel_z; it touches the flat road at rest below the free radius minus
         the hub's design height, 0.316 - 0.2988325 m -->
    <fixed name="tyre" stiffness="200000" springlength="0.0171675 100">
      <joint joint="wheel_z" coef="1"/>
    </fixed>
    <!-- bump stops: the same at both ends of the travel (envs/vehicle.py), so each stage is
         one dead-band spring pushing back below the compression and above the rebound contact -->
    <fixed name="bump_stop" stiffness="50000" springlength="-0.06 0.055">
      <joint joint="body_z" coef="1"/>
      <joint joint="wheel_z" coef="-1"/>
    </fixed>
    <fixed name="bump_stop_progressive" stiffness="3000000" springlength="-0.07 0.065">
      <joint joint="body_z" coef="1"/>
      <joint joint="wheel_z" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="damper" tendon="suspension" gainprm="1" ctrllimited="false"/>
    <general name="tyre_damping" tendon="tyre" gainprm="1" ctrllimited="false"/>
  </actuator>
</mujoco>
