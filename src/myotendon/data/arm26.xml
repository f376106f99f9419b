<!-- Imported from arm26.osim by myotendon.interop.osim (docs/interop.md).
     The OpenSim Development Team (Reinbolt, J; Seth, A; Habib, A; Hamner, S) adapted from a model originally created by Kate Holzbaur (11/22/04) License: Creative Commons (CCBY 3.0). You are free to distribute, remix, tweak, and build upon this work, even commercially, as long as you credit us for the original creation. http://creativecommons.org/licenses/by/3.0/ Holzbaur, K.R.S., Murray, W.M., Delp, S.L. A Model of the Upper Extremity for Simulating Musculoskeletal Surgery and Analyzing Neuromuscular Control. Annals of Biomedical Engineering, vol 33, pp 829–840, 2005 -->
<mujoco model="arm26">
  <compiler angle="radian" autolimits="true" balanceinertia="true" />
  <option timestep="0.001" integrator="implicitfast" gravity="0 -9.8066 0" />
  <default>
    <geom contype="0" conaffinity="0" rgba="0.8 0.8 0.75 0.4" />
    <site size="0.003" rgba="0.8 0.2 0.2 1" />
  </default>
  <worldbody>
    <body name="base" pos="0 0.8 0" quat="1 0 0 0">
      <inertial pos="0 0 0" mass="1e-06" fullinertia="1e-09 1e-09 1e-09 0 0 0" />
      <body name="r_humerus" pos="-0.017545 -0.007 0.17" quat="1 0 0 0">
        <inertial pos="0 -0.180496 0" mass="1.864572" fullinertia="0.01481 0.004551 0.013193 0 0 0" />
        <joint name="r_shoulder_elev" type="hinge" axis="-0.0588980197 0.00229999999 0.998261355" pos="0 0 0" range="-1.57079633 3.14159265" limited="false" />
        <body name="r_ulna_radius_hand" pos="0.0061 -0.2904 -0.0123" quat="1 0 0 0">
          <inertial pos="0 -0.181479 0" mass="1.534315" fullinertia="0.019281 0.001571 0.020062 0 0 0" />
          <joint name="r_elbow_flex" type="hinge" axis="0.04940001 0.03660001 0.99810825" pos="0 0 0" range="0 2.26892803" limited="false" />
          <site name="TRIlong-P5" pos="-0.0219 0.01046 -0.00078" />
          <site name="TRIlat-P5" pos="-0.0219 0.01046 -0.00078" />
          <site name="TRImed-P5" pos="-0.0219 0.01046 -0.00078" />
          <site name="BIClong-P9" pos="0.00751 -0.04839 0.02179" />
          <site name="BICshort-P6" pos="0.00751 -0.04839 0.02179" />
          <site name="BRA-P2" pos="-0.0032 -0.0239 0.0009" />
        </body>
        <site name="TRIlong-P2" pos="-0.02714 -0.11441 -0.00664" />
        <site name="TRIlong-P3" pos="-0.03184 -0.22637 -0.01217" />
        <site name="TRIlong-P4" pos="-0.01743 -0.26757 -0.01208" />
        <geom name="TRI" pos="0.0028 -0.2919 -0.0069" quat="0.994530139 -0.0700498022 0.00229591354 0.0774438951" type="cylinder" size="0.016 0.025" />
        <geom name="TRIlonghh" pos="-0.0078 -0.0041 -0.0014" quat="-0.414199657 -0.226398884 0.879895757 0.0544577527" type="sphere" size="0.02" />
        <site name="TRIlonghh-side" pos="-0.0304069017 -0.00685143166 -0.0209283799" />
        <site name="TRIlat-P1" pos="-0.00599 -0.12646 0.00428" />
        <site name="TRIlat-P2" pos="-0.02344 -0.14528 0.00928" />
        <site name="TRIlat-P3" pos="-0.03184 -0.22637 -0.01217" />
        <site name="TRIlat-P4" pos="-0.01743 -0.26757 -0.01208" />
        <site name="TRImed-P1" pos="-0.00838 -0.13695 -0.00906" />
        <site name="TRImed-P2" pos="-0.02601 -0.15139 -0.0108" />
        <site name="TRImed-P3" pos="-0.03184 -0.22637 -0.01217" />
        <site name="TRImed-P4" pos="-0.01743 -0.26757 -0.01208" />
        <site name="BIClong-P3" pos="0.02131 0.01793 0.01028" />
        <site name="BIClong-P4" pos="0.02378 -0.00511 0.01201" />
        <site name="BIClong-P5" pos="0.01345 -0.02827 0.00136" />
        <site name="BIClong-P6" pos="0.01068 -0.07736 -0.00165" />
        <site name="BIClong-P7" pos="0.01703 -0.12125 0.00024" />
        <site name="BIClong-P8" pos="0.0228 -0.1754 -0.0063" />
        <geom name="BIClonghh" pos="0.0033 0.0073 0.0003" quat="-0.227667407 0.774129581 -0.117987168 -0.578765904" type="sphere" size="0.02" />
        <site name="BIClonghh-side" pos="0.0166862094 0.0333547948 0.0067774275" />
        <site name="BICshort-P3" pos="0.01117 -0.07576 -0.01101" />
        <site name="BICshort-P4" pos="0.01703 -0.12125 -0.01079" />
        <site name="BICshort-P5" pos="0.0228 -0.1754 -0.0063" />
        <site name="BRA-P1" pos="0.0068 -0.1739 -0.0036" />
      </body>
      <site name="TRIlong-P1" pos="-0.05365 -0.01373 0.14723" />
      <geom name="TRIlongglen" pos="-0.043905 -0.0039 0.1478" quat="0.351543548 0.110519922 -0.628373085 0.68509105" type="cylinder" size="0.003 0.015" />
      <site name="TRIlongglen-side" pos="-0.0471828223 -0.00235747566 0.15046955" />
      <site name="BIClong-P1" pos="-0.039235 0.00347 0.14795" />
      <site name="BIClong-P2" pos="-0.028945 0.01391 0.15639" />
      <site name="BICshort-P1" pos="0.004675 -0.01231 0.13475" />
      <site name="BICshort-P2" pos="-0.007075 -0.04004 0.14507" />
    </body>
  </worldbody>
  <tendon>
    <spatial name="TRIlong" width="0.002">
      <site site="TRIlong-P1" />
      <geom geom="TRIlonghh" sidesite="TRIlonghh-side" />
      <site site="TRIlong-P2" />
      <site site="TRIlong-P3" />
      <site site="TRIlong-P4" />
      <geom geom="TRI" />
      <site site="TRIlong-P5" />
    </spatial>
    <spatial name="TRIlat" width="0.002">
      <site site="TRIlat-P1" />
      <site site="TRIlat-P2" />
      <site site="TRIlat-P3" />
      <site site="TRIlat-P4" />
      <geom geom="TRI" />
      <site site="TRIlat-P5" />
    </spatial>
    <spatial name="TRImed" width="0.002">
      <site site="TRImed-P1" />
      <site site="TRImed-P2" />
      <site site="TRImed-P3" />
      <site site="TRImed-P4" />
      <geom geom="TRI" />
      <site site="TRImed-P5" />
    </spatial>
    <spatial name="BIClong" width="0.002">
      <site site="BIClong-P1" />
      <site site="BIClong-P2" />
      <geom geom="BIClonghh" sidesite="BIClonghh-side" />
      <site site="BIClong-P3" />
      <site site="BIClong-P4" />
      <site site="BIClong-P5" />
      <site site="BIClong-P6" />
      <site site="BIClong-P7" />
      <site site="BIClong-P8" />
      <site site="BIClong-P9" />
    </spatial>
    <spatial name="BICshort" width="0.002">
      <site site="BICshort-P1" />
      <site site="BICshort-P2" />
      <site site="BICshort-P3" />
      <site site="BICshort-P4" />
      <site site="BICshort-P5" />
      <site site="BICshort-P6" />
    </spatial>
    <spatial name="BRA" width="0.002">
      <site site="BRA-P1" />
      <geom geom="TRI" />
      <site site="BRA-P2" />
    </spatial>
  </tendon>
  <keyframe>
    <key name="default" qpos="0 0" />
  </keyframe>
</mujoco>
