<!--
  A mass hanging from the ceiling by one muscle: the simplest check of the coupling, and the
  scene of benchmarks/coupled.py (which builds n copies of it side by side).

  Numbers: the muscle is Geyer & Herr (2010)'s gastrocnemius (GAS: F_max 1500 N, l_opt 0.05 m,
  l_slack 0.40 m, v_max 12 l_opt/s; Table I, docs/model.md §7), see hanging_mass_muscles.toml. The path
  runs from a ceiling site at z = 1 m to a site 0.05 m above the centre of the mass (at z = 0.5 m), so at qpos0 its length
  is l_opt + l_slack = 0.45 m. The 20 kg mass weighs 196 N, 13 % of F_max, so the muscle lifts
  it at moderate excitation. Timestep 1 ms, MuJoCo's default Euler integrator. The slide range
  (+-0.2 m) only keeps a runaway mass in view; no collisions (contype 0).
-->
<mujoco model="hanging_mass">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="Euler"/>
  <worldbody>
    <geom name="ceiling" type="box" size="0.1 0.1 0.005" pos="0 0 1.005" contype="0" conaffinity="0"
          rgba="0.6 0.6 0.6 1"/>
    <site name="origin" pos="0 0 1"/>
    <body name="mass" pos="0 0 0.5">
      <joint name="lift" type="slide" axis="0 0 1" range="-0.2 0.2"/>
      <geom name="mass" type="sphere" size="0.05" mass="20" contype="0" conaffinity="0"
            rgba="0.3 0.4 0.8 1"/>
      <site name="insertion" pos="0 0 0.05"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="lifter" width="0.005">
      <site site="origin"/>
      <site site="insertion"/>
    </spatial>
  </tendon>
</mujoco>
