<!-- A test model for the conversion of MuJoCo muscles (myotendon.interop): a forearm on an elbow
     hinge with four MuJoCo muscles, written for this project (myotendon.interop.mujoco_example()).
     - BIC: <muscle> with an explicit force, wrapping over a cylinder at the elbow;
     - TRI: <muscle> with the force left automatic (force = -1: MuJoCo sets F0 = scale / acc0);
     - BRA: a <general> actuator of muscle type (dyntype, gaintype, biastype "muscle");
     - ANC: a short muscle with a large moment arm, whose length range is wider than MuJoCo's
       operating range can cover, so MuJoCo's implied tendon length is negative;
     - ligament: a passive fixed tendon with stiffness and no actuator. -->
<mujoco model="elbow_mj_muscles">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="Euler"/>
  <default>
    <geom contype="0" conaffinity="0"/>
    <site size="0.004"/>
  </default>
  <worldbody>
    <geom name="humerus" type="capsule" fromto="0 0 0.3 0 0 0" size="0.02" mass="1.8"/>
    <site name="bic_origin" pos="0.02 0 0.4"/>
    <site name="tri_origin" pos="-0.02 0 0.25"/>
    <site name="bra_origin" pos="0.015 0 0.2"/>
    <site name="anc_origin" pos="-0.03 0 0.04"/>
    <site name="elbow_back" pos="-0.06 0 0"/>
    <body name="forearm">
      <joint name="elbow" type="hinge" axis="0 -1 0" range="0 2.3"/>
      <geom name="trochlea" type="cylinder" zaxis="0 1 0" size="0.018 0.01"/>
      <geom name="ulna" type="capsule" fromto="0 0 0 0 0 -0.27" size="0.015" mass="1.5"/>
      <site name="bic_insertion" pos="0.015 0 -0.05"/>
      <site name="bra_insertion" pos="0.01 0 -0.03"/>
      <site name="tri_insertion" pos="-0.02 0 0.02"/>
      <site name="anc_insertion" pos="-0.03 0 -0.02"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="BIC" width="0.003">
      <site site="bic_origin"/><site site="bic_insertion"/>
    </spatial>
    <spatial name="TRI" width="0.003">
      <site site="tri_origin"/><geom geom="trochlea" sidesite="elbow_back"/>
      <site site="tri_insertion"/>
    </spatial>
    <spatial name="BRA" width="0.003">
      <site site="bra_origin"/><site site="bra_insertion"/>
    </spatial>
    <spatial name="ANC" width="0.003">
      <site site="anc_origin"/><site site="anc_insertion"/>
    </spatial>
    <fixed name="ligament" stiffness="5" springlength="0.5">
      <joint joint="elbow" coef="0.3"/>
    </fixed>
  </tendon>
  <actuator>
    <muscle name="BIC" tendon="BIC" force="600" vmax="10"/>
    <muscle name="TRI" tendon="TRI" scale="400" vmax="10"/>
    <general name="BRA" tendon="BRA" dyntype="muscle" gaintype="muscle" biastype="muscle"
             dynprm="0.01 0.04 0" gainprm="0.75 1.05 900 200 0.5 1.6 10 1.3 1.2"
             biasprm="0.75 1.05 900 200 0.5 1.6 10 1.3 1.2"/>
    <muscle name="ANC" tendon="ANC" force="150" vmax="10"/>
  </actuator>
</mujoco>
