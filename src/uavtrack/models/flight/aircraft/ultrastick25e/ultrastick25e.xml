<?xml version="1.0"?>
<!--
  E-flite Ultrastick 25e (UMN UAV lab "Thor"), JSBSim flight dynamics model of uavtrack.

  Written by the uavtrack team from the public UMN figures (docs/theory/ultrastick-model.md, data
  provenance; docs/theory/nonlinear-flight.md, aircraft definition). UMN's own JSBSim files are not used.

  Figures taken from the data (the UMN lateral models, docs/theory/ultrastick-model.md, data provenance):
    mass 1.959 kg; Ixx 0.07151, Iyy 0.08636, Izz 0.15364 kg m^2, Ixz +0.014 kg m^2 in the data's sign
      (inertia-tensor off-diagonal = -Ixz), written below as ixz = -0.014: with JSBSim's default
      reading of the products of inertia this reproduces UMN's Ldr = -5.0 (the other sign gives +28,
      docs/theory/ultrastick-model.md, inertia sign);
    wing area 0.3097 m^2, span 1.27 m, chord 0.25 m;
    CG at x 0.222 m, aero reference at x 0.2175 m (structural frame: x aft, y right, z up, z 0.046 m);
    lift   CL0 0.1086, CLalpha 4.58, CLq 6.1639 (per rad, q_hat = q c / 2V);
    drag   CD0 0.0434, CL at minimum drag 0.23, Oswald factor 0.75 (aspect ratio b^2/S = 5.208);
    pitch  Cm0 -0.0278, Cmalpha -0.723, Cmq -13.5664, Cmde -0.8488;
    side   CYb -0.4889, CYp -0.0375, CYr 0.1500, CYdr 0.1913;
    roll   Clb -0.0545, Clp -0.4496, Clr 0.1086, Clda +0.1646, Cldr 0.0115;
    yaw    Cnb 0.0723, Cnp 0.1180, Cnr -0.1833, Cnda -0.0574, Cndr -0.1811
    (rates p_hat = p b / 2V, r_hat = r b / 2V; Clda and Cnda negated from UMN so that delta_a > 0
    gives a positive roll rate, docs/theory/ultrastick-model.md, signs; delta_r > 0 is trailing edge left).
  Surface limits: aileron +-25 deg, rudder +-10 deg (docs/theory/ultrastick-model.md, limits).

  Numbers that are ours (no public source gives them for this airframe):
    CL_de 0.30 per rad (= -Cmde c / l_t with a tail arm l_t of about 0.7 m);
    elevator limit +-25 deg;
    stall: the lift slope holds to |alpha| = 0.24 rad, then CL falls (1.0 at 0.3 rad, 0 at 90 deg);
      an extra drag beyond that, 0.215 at 0.5 rad and 1.2 at 90 deg (ground handling and upsets only);
    motor: JSBSim electric engine, 300 W shaft power at full throttle, power = 300 W * throttle^2.5
      (channel "Motor"; trim throttle near UMN's 0.569 at 17 m/s, level flight possible to 25 m/s,
      static thrust about 15 N at full throttle) (engine/ultrastick25e_motor.xml);
    propeller: 12 in, fixed pitch, CT(J) = 0.115 - 0.04 J - 0.2 J^2, CP(J) = 0.055 - 0.01 J - 0.07 J^2,
      ixx 8e-4 kg m^2, on the thrust line at the nose (engine/ultrastick25e_prop.xml); below 3000 rpm
      the speed controller limits the motor to constant torque (channel "Motor");
    gear: tail-dragger, mains at x 0.15 m, y +-0.14 m, z -0.14 m, 2000 N/m, 60 N s/m; tail wheel at
      x 1.00 m, z 0.0 m, 400 N/m, 12 N s/m, steered with the rudder (+-20 deg at full rudder);
      static / dynamic / rolling friction 0.8 / 0.5 / 0.03 (tail wheel rolling 0.05); tyre side force
      linear in slip up to the static friction at 1 deg (table CORNERING_COEFF, about six times
      JSBSim's default cornering stiffness, so that the tail-down roll stays straight against the
      yaw component of the propeller torque at 9.4 deg nose-up); wheel brakes on
      the mains, the brake command scaled by 0.5 so that full braking does not nose the aircraft over;
    airframe contacts (nose, wing tips, fin top, belly) 5000 N/m, 200 N s/m;
    IMU (EYEPOINT) at the CG.
  The actuators (2nd order, 4 Hz, damping 0.7) run in the Python wrapper at the step rate; the channels
  below map the normalized actual positions to radians and apply the surface limits.
-->
<fdm_config name="ultrastick25e" version="2.0" release="BETA"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:noNamespaceSchemaLocation="http://jsbsim.sourceforge.net/JSBSim.xsd">

  <fileheader>
    <author> uavtrack developers </author>
    <description> E-flite Ultrastick 25e, from the public UMN UAV lab figures </description>
    <version> 1.0 </version>
  </fileheader>

  <metrics>
    <wingarea unit="M2"> 0.3097 </wingarea>
    <wingspan unit="M"> 1.27 </wingspan>
    <chord unit="M"> 0.25 </chord>
    <htailarea unit="M2"> 0.06 </htailarea>
    <htailarm unit="M"> 0.70 </htailarm>
    <vtailarea unit="M2"> 0.03 </vtailarea>
    <vtailarm unit="M"> 0.70 </vtailarm>
    <location name="AERORP" unit="M">
      <x> 0.2175 </x> <y> 0.0 </y> <z> 0.046 </z>
    </location>
    <location name="EYEPOINT" unit="M">
      <x> 0.222 </x> <y> 0.0 </y> <z> 0.046 </z>
    </location>
    <location name="VRP" unit="M">
      <x> 0.222 </x> <y> 0.0 </y> <z> 0.046 </z>
    </location>
  </metrics>

  <mass_balance>
    <ixx unit="KG*M2"> 0.07151 </ixx>
    <iyy unit="KG*M2"> 0.08636 </iyy>
    <izz unit="KG*M2"> 0.15364 </izz>
    <ixy unit="KG*M2"> 0.0 </ixy>
    <ixz unit="KG*M2"> -0.014 </ixz>
    <iyz unit="KG*M2"> 0.0 </iyz>
    <emptywt unit="KG"> 1.959 </emptywt>
    <location name="CG" unit="M">
      <x> 0.222 </x> <y> 0.0 </y> <z> 0.046 </z>
    </location>
  </mass_balance>

  <ground_reactions>
    <contact type="BOGEY" name="LEFT_MAIN">
      <location unit="M"> <x> 0.15 </x> <y> -0.14 </y> <z> -0.14 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.03 </rolling_friction>
      <spring_coeff unit="N/M"> 2000.0 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 60.0 </damping_coeff>
      <max_steer unit="DEG"> 0.0 </max_steer>
      <!-- side-force coefficient against slip angle [deg]: linear to the static friction at 1 deg -->
      <table name="CORNERING_COEFF" type="internal">
        <tableData>
          -90.0  -0.5
           -2.0  -0.8
           -1.0  -0.8
            0.0   0.0
            1.0   0.8
            2.0   0.8
           90.0   0.5
        </tableData>
      </table>
      <brake_group> LEFT </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="RIGHT_MAIN">
      <location unit="M"> <x> 0.15 </x> <y> 0.14 </y> <z> -0.14 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.03 </rolling_friction>
      <spring_coeff unit="N/M"> 2000.0 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 60.0 </damping_coeff>
      <max_steer unit="DEG"> 0.0 </max_steer>
      <!-- side-force coefficient against slip angle [deg]: linear to the static friction at 1 deg -->
      <table name="CORNERING_COEFF" type="internal">
        <tableData>
          -90.0  -0.5
           -2.0  -0.8
           -1.0  -0.8
            0.0   0.0
            1.0   0.8
            2.0   0.8
           90.0   0.5
        </tableData>
      </table>
      <brake_group> RIGHT </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="TAIL_WHEEL">
      <location unit="M"> <x> 1.00 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.05 </rolling_friction>
      <spring_coeff unit="N/M"> 400.0 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 12.0 </damping_coeff>
      <max_steer unit="DEG"> -20.0 </max_steer>
      <!-- side-force coefficient against slip angle [deg]: linear to the static friction at 1 deg -->
      <table name="CORNERING_COEFF" type="internal">
        <tableData>
          -90.0  -0.5
           -2.0  -0.8
           -1.0  -0.8
            0.0   0.0
            1.0   0.8
            2.0   0.8
           90.0   0.5
        </tableData>
      </table>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="STRUCTURE" name="NOSE">
      <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.05 </z> </location>
      <static_friction> 1.0 </static_friction>
      <dynamic_friction> 0.8 </dynamic_friction>
      <spring_coeff unit="N/M"> 5000.0 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 200.0 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="LEFT_WING_TIP">
      <location unit="M"> <x> 0.25 </x> <y> -0.635 </y> <z> 0.10 </z> </location>
      <static_friction> 1.0 </static_friction>
      <dynamic_friction> 0.8 </dynamic_friction>
      <spring_coeff unit="N/M"> 5000.0 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 200.0 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="RIGHT_WING_TIP">
      <location unit="M"> <x> 0.25 </x> <y> 0.635 </y> <z> 0.10 </z> </location>
      <static_friction> 1.0 </static_friction>
      <dynamic_friction> 0.8 </dynamic_friction>
      <spring_coeff unit="N/M"> 5000.0 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 200.0 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="FIN_TOP">
      <location unit="M"> <x> 1.05 </x> <y> 0.0 </y> <z> 0.22 </z> </location>
      <static_friction> 1.0 </static_friction>
      <dynamic_friction> 0.8 </dynamic_friction>
      <spring_coeff unit="N/M"> 5000.0 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 200.0 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="BELLY">
      <location unit="M"> <x> 0.55 </x> <y> 0.0 </y> <z> -0.01 </z> </location>
      <static_friction> 1.0 </static_friction>
      <dynamic_friction> 0.8 </dynamic_friction>
      <spring_coeff unit="N/M"> 5000.0 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 200.0 </damping_coeff>
    </contact>
  </ground_reactions>

  <propulsion>
    <engine file="ultrastick25e_motor">
      <thruster file="ultrastick25e_prop">
        <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.046 </z> </location>
        <orient unit="DEG"> <roll> 0.0 </roll> <pitch> 0.0 </pitch> <yaw> 0.0 </yaw> </orient>
        <sense> 1 </sense>
        <p_factor> 0.0 </p_factor>
      </thruster>
    </engine>
  </propulsion>

  <system name="uavtrack-inputs">
    <property value="0.0"> fcs/wheel-brake-cmd-norm </property>
  </system>

  <flight_control name="uavtrack-ultrastick25e">
    <channel name="Roll">
      <summer name="fcs/roll-cmd-sum">
        <input> fcs/aileron-cmd-norm </input>
        <input> fcs/roll-trim-cmd-norm </input>
        <clipto> <min> -1.0 </min> <max> 1.0 </max> </clipto>
      </summer>
      <pure_gain name="fcs/da-rad">
        <input> fcs/roll-cmd-sum </input>
        <gain> 0.4363323 </gain>
      </pure_gain>
    </channel>
    <channel name="Pitch">
      <summer name="fcs/pitch-cmd-sum">
        <input> fcs/elevator-cmd-norm </input>
        <input> fcs/pitch-trim-cmd-norm </input>
        <clipto> <min> -1.0 </min> <max> 1.0 </max> </clipto>
      </summer>
      <pure_gain name="fcs/de-rad">
        <input> fcs/pitch-cmd-sum </input>
        <gain> 0.4363323 </gain>
      </pure_gain>
    </channel>
    <channel name="Yaw">
      <summer name="fcs/yaw-cmd-sum">
        <input> fcs/rudder-cmd-norm </input>
        <input> fcs/yaw-trim-cmd-norm </input>
        <clipto> <min> -1.0 </min> <max> 1.0 </max> </clipto>
      </summer>
      <pure_gain name="fcs/dr-rad">
        <input> fcs/yaw-cmd-sum </input>
        <gain> 0.1745329 </gain>
      </pure_gain>
      <!-- delta_r > 0 (trailing edge left) yaws the nose left: the tail wheel (max_steer < 0) follows -->
      <pure_gain name="fcs/tail-wheel-steer-norm">
        <input> fcs/yaw-cmd-sum </input>
        <gain> -1.0 </gain>
        <output> fcs/steer-cmd-norm </output>
      </pure_gain>
    </channel>
    <channel name="Motor">
      <!-- Motor and speed controller: shaft power = rated power * throttle^2.5 (a voltage-controlled
           motor on a fixed-pitch propeller, whose power grows about as rpm^3), and below 3000 rpm
           the current limit holds a constant torque (power proportional to rpm), so that the
           electric engine's constant power does not give an unbounded torque at standstill; the
           floor of 1e-5 lets the motor start. -->
      <fcs_function name="fcs/motor-power-fraction">
        <function>
          <product>
            <pow> <property> fcs/throttle-cmd-norm </property> <value> 2.5 </value> </pow>
            <table>
              <independentVar lookup="row"> propulsion/engine/propeller-rpm </independentVar>
              <tableData>
                   0.0   0.00001
                3000.0   1.00000
              </tableData>
            </table>
          </product>
        </function>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
        <output> fcs/throttle-pos-norm </output>
      </fcs_function>
    </channel>
    <channel name="Brakes">
      <pure_gain name="fcs/wheel-brake-scaled">
        <input> fcs/wheel-brake-cmd-norm </input>
        <gain> 0.5 </gain>
        <clipto> <min> 0.0 </min> <max> 0.5 </max> </clipto>
        <output> fcs/left-brake-cmd-norm </output>
        <output> fcs/right-brake-cmd-norm </output>
      </pure_gain>
    </channel>
  </flight_control>

  <aerodynamics>
    <!-- Lift slope up to |alpha| = 0.24 rad, then a soft stall (the stall numbers are ours). -->
    <function name="aero/function/CL-alpha">
      <table>
        <independentVar lookup="row"> aero/alpha-rad </independentVar>
        <tableData>
          -1.5700   0.0000
          -0.5000  -0.6000
          -0.3000  -0.8000
          -0.2400  -0.9906
           0.2400   1.2078
           0.3000   1.0000
           0.5000   0.8000
           1.5700   0.0000
        </tableData>
      </table>
    </function>
    <function name="aero/function/alpha-lin-rad">
      <table>
        <independentVar lookup="row"> aero/alpha-rad </independentVar>
        <tableData>
          -0.6   -0.6
           0.6    0.6
        </tableData>
      </table>
    </function>
    <function name="aero/function/beta-lin-rad">
      <table>
        <independentVar lookup="row"> aero/beta-rad </independentVar>
        <tableData>
          -0.5   -0.5
           0.5    0.5
        </tableData>
      </table>
    </function>
    <function name="aero/function/CL">
      <sum>
        <property> aero/function/CL-alpha </property>
        <product> <value> 6.1639 </value> <property> aero/ci2vel </property> <property> velocities/q-aero-rad_sec </property> </product>
        <product> <value> 0.30 </value> <property> fcs/de-rad </property> </product>
      </sum>
    </function>

    <axis name="LIFT">
      <function name="aero/force/lift">
        <description> Lift: CL0 + CLalpha alpha + CLq q_hat + CL_de delta_e </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> aero/function/CL </property>
        </product>
      </function>
    </axis>

    <axis name="DRAG">
      <function name="aero/force/drag">
        <description> Drag: CD0 + (CL - CL_mindrag)^2 / (pi e AR), plus the post-stall term </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <sum>
            <value> 0.0434 </value>
            <product>
              <value> 0.081492 </value>
              <pow> <difference> <property> aero/function/CL </property> <value> 0.23 </value> </difference> <value> 2.0 </value> </pow>
            </product>
            <table>
              <independentVar lookup="row"> aero/alpha-rad </independentVar>
              <tableData>
                -1.5700   1.2000
                -0.5000   0.2150
                -0.2400   0.0000
                 0.2400   0.0000
                 0.5000   0.2150
                 1.5700   1.2000
              </tableData>
            </table>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="SIDE">
      <function name="aero/force/side">
        <description> Side force: CYb beta + CYp p_hat + CYr r_hat + CYdr delta_r </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <sum>
            <product> <value> -0.4889 </value> <property> aero/function/beta-lin-rad </property> </product>
            <product> <value> -0.0375 </value> <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> </product>
            <product> <value> 0.1500 </value> <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> </product>
            <product> <value> 0.1913 </value> <property> fcs/dr-rad </property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="ROLL">
      <function name="aero/moment/roll">
        <description> Roll: Clb beta + Clp p_hat + Clr r_hat + Clda delta_a + Cldr delta_r </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <sum>
            <product> <value> -0.0545 </value> <property> aero/function/beta-lin-rad </property> </product>
            <product> <value> -0.4496 </value> <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> </product>
            <product> <value> 0.1086 </value> <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> </product>
            <product> <value> 0.1646 </value> <property> fcs/da-rad </property> </product>
            <product> <value> 0.0115 </value> <property> fcs/dr-rad </property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="PITCH">
      <function name="aero/moment/pitch">
        <description> Pitch: Cm0 + Cmalpha alpha + Cmq q_hat + Cmde delta_e </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/cbarw-ft </property>
          <sum>
            <value> -0.0278 </value>
            <product> <value> -0.723 </value> <property> aero/function/alpha-lin-rad </property> </product>
            <product> <value> -13.5664 </value> <property> aero/ci2vel </property> <property> velocities/q-aero-rad_sec </property> </product>
            <product> <value> -0.8488 </value> <property> fcs/de-rad </property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="YAW">
      <function name="aero/moment/yaw">
        <description> Yaw: Cnb beta + Cnp p_hat + Cnr r_hat + Cnda delta_a + Cndr delta_r </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <sum>
            <product> <value> 0.0723 </value> <property> aero/function/beta-lin-rad </property> </product>
            <product> <value> 0.1180 </value> <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> </product>
            <product> <value> -0.1833 </value> <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> </product>
            <product> <value> -0.0574 </value> <property> fcs/da-rad </property> </product>
            <product> <value> -0.1811 </value> <property> fcs/dr-rad </property> </product>
          </sum>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
