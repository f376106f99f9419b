<!--
  A planar (sagittal) arm: shoulder flexion-extension and elbow flexion-extension, seven muscles
  on spatial tendons through via points, wrapping over the humeral head and the distal humerus.

  Frame: x forward, z up, hinge axes along -y, so a positive angle is flexion (the arm or the
  forearm swings forward and up); at q = 0 the arm hangs straight down.

  Sources of the numbers:
  - Segments from OpenSim's arm26 model (Holzbaur, Murray & Delp 2005, Ann Biomed Eng 33:829, as
    distributed with OpenSim, file arm26.osim): humerus mass 1.864572 kg, centre of mass
    0.180496 m below the shoulder, inertia (0.01481, 0.013193, 0.004551) kg m^2 about the centre
    of mass; elbow 0.2904 m below the shoulder; ulna-radius-hand mass 1.534315 kg, centre of
    mass 0.181479 m below the elbow, inertia (0.019281, 0.020062, 0.001571) kg m^2. arm26's
    long-axis inertia (its y) is our z; its flexion axis (z) is our y.
  - Joint ranges: shoulder -0.6 to 1.55 rad (-34 to 89 deg), inside the range over which every
    muscle's moment arm keeps its anatomical sign in this planar geometry (beyond it the
    posterior deltoid, the short biceps head and the long triceps head flip, which real paths
    avoid by wrapping in 3-D; the posterior deltoid's path jumps by 3 cm at 1.6095 rad). The
    upper end leaves that flip a margin, since the soft limit lets a fast arm pass its range
    by a few hundredths of a radian (with 1.6 a random-excitation run reached 1.6165 rad and
    its deltoid path jumped on the way back); elbow 0 to 2.443 rad (0 to 140 deg; arm26 allows 0 to 130 deg).
  - Muscle paths: drawn for this planar model (arm26's are 3-D with wrap ellipsoids), placed
    so the moment arms match the published ranges: elbow flexion arm of the biceps about 2 cm
    extended and 4-4.5 cm at 90 deg, brachialis 1 to 2.5 cm, triceps about -2 cm throughout
    (Murray, Delp & Buchanan 1995, J Biomech 28:513); shoulder arms of the deltoids and of the
    long heads about 2-3.5 cm (Kuechle et al. 1997, J Shoulder Elbow Surg 6:429). The tests
    print them over the range of motion. Muscle parameters: planar_arm_muscles.toml.
-->
<mujoco model="planar_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="Euler"/>
  <default>
    <!-- stiffer joint limits than MuJoCo's default (time constant 0.02 s): a fully active
         triceps pushes only a few degrees into the elbow's stop (5 dt = 5 ms keeps it stable) -->
    <joint solreflimit="0.005 1"/>
    <geom contype="0" conaffinity="0"/>
    <site size="0.004" rgba="0.9 0.6 0.2 1"/>
  </default>
  <worldbody>
    <!-- thorax and scapula (fixed): origins of the shoulder muscles -->
    <geom name="scapula" type="capsule" fromto="-0.06 0 0.06 0.05 0 0.06" size="0.012"
          rgba="0.8 0.8 0.75 1"/>
    <site name="DELTant_origin" pos="0.03 0 0.03"/>
    <site name="DELTpost_origin" pos="-0.035 0 0.03"/>
    <site name="supraglenoid" pos="0.01 0 0.035"/>
    <site name="coracoid" pos="0.028 0 0.015"/>
    <site name="infraglenoid" pos="-0.025 0 -0.025"/>
    <!-- side sites of the humeral-head wrap, fixed on the scapula: paths pass in front of
         (deltoid, biceps) or behind (deltoid, triceps) the head whatever the arm's angle -->
    <site name="head_front" pos="0.06 0 0"/>
    <site name="head_back" pos="-0.06 0 0"/>
    <body name="humerus" pos="0 0 0">
      <joint name="shoulder" type="hinge" axis="0 -1 0" range="-0.6 1.55"/>
      <inertial pos="0 0 -0.180496" mass="1.864572" diaginertia="0.01481 0.013193 0.004551"/>
      <geom name="humerus" type="capsule" fromto="0 0 0 0 0 -0.2904" size="0.018"
            rgba="0.85 0.85 0.8 1"/>
      <!-- humeral head as a wrapping cylinder along the shoulder axis -->
      <geom name="humeral_head" type="cylinder" zaxis="0 1 0" size="0.022 0.01"
            rgba="0.85 0.85 0.8 0.4"/>
      <site name="deltoid_tuberosity_ant" pos="0.01 0 -0.13"/>
      <site name="deltoid_tuberosity_post" pos="-0.005 0 -0.13"/>
      <site name="biceps_via" pos="0.03 0 -0.2"/>
      <site name="brachialis_origin" pos="0.01 0 -0.17"/>
      <site name="TRIlat_origin" pos="-0.01 0 -0.12"/>
      <site name="triceps_via" pos="-0.025 0 -0.22"/>
      <!-- distal humerus (trochlea) as a wrapping cylinder along the elbow axis -->
      <geom name="trochlea" type="cylinder" pos="0 0 -0.2904" zaxis="0 1 0" size="0.018 0.01"
            rgba="0.85 0.85 0.8 0.4"/>
      <site name="trochlea_back" pos="-0.04 0 -0.2904"/>
      <body name="forearm" pos="0 0 -0.2904">
        <joint name="elbow" type="hinge" axis="0 -1 0" range="0 2.443"/>
        <inertial pos="0 0 -0.181479" mass="1.534315" diaginertia="0.019281 0.020062 0.001571"/>
        <geom name="forearm" type="capsule" fromto="0 0 0 0 0 -0.25" size="0.014"
              rgba="0.85 0.85 0.8 1"/>
        <geom name="hand" type="capsule" fromto="0 0 -0.26 0 0 -0.34" size="0.02"
              rgba="0.9 0.8 0.7 1"/>
        <site name="radial_tuberosity" pos="0.015 0 -0.045"/>
        <site name="ulnar_tuberosity" pos="0.005 0 -0.025"/>
        <site name="olecranon" pos="-0.022 0 0.02"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="DELTant" width="0.004">
      <site site="DELTant_origin"/><geom geom="humeral_head" sidesite="head_front"/>
      <site site="deltoid_tuberosity_ant"/>
    </spatial>
    <spatial name="DELTpost" width="0.004">
      <site site="DELTpost_origin"/><geom geom="humeral_head" sidesite="head_back"/>
      <site site="deltoid_tuberosity_post"/>
    </spatial>
    <spatial name="BIClong" width="0.004">
      <site site="supraglenoid"/><geom geom="humeral_head" sidesite="head_front"/>
      <site site="biceps_via"/><site site="radial_tuberosity"/>
    </spatial>
    <spatial name="BICshort" width="0.004">
      <site site="coracoid"/><geom geom="humeral_head" sidesite="head_front"/>
      <site site="biceps_via"/><site site="radial_tuberosity"/>
    </spatial>
    <spatial name="BRA" width="0.004">
      <site site="brachialis_origin"/><site site="ulnar_tuberosity"/>
    </spatial>
    <spatial name="TRIlong" width="0.004">
      <site site="infraglenoid"/><geom geom="humeral_head"/>
      <site site="triceps_via"/>
      <geom geom="trochlea" sidesite="trochlea_back"/><site site="olecranon"/>
    </spatial>
    <spatial name="TRIlat" width="0.004">
      <site site="TRIlat_origin"/><site site="triceps_via"/>
      <geom geom="trochlea" sidesite="trochlea_back"/><site site="olecranon"/>
    </spatial>
  </tendon>
  <keyframe>
    <!-- near where the relaxed arm (all excitations 0.02-0.08) comes to rest -->
    <key name="rest" qpos="0.27 1.0"/>
  </keyframe>
</mujoco>
