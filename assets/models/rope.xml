<!-- The rope task: a 10-link linkage (capsules on ball joints) lying on a table top at z = 0.
     Link 0 is tied to the world by a ball joint at the origin; the free end of link 9 is held
     by the mocap gripper through a connect equality (a point grasp). Keypoints k0..k9 sit at
     the link centres, from the fixed end to the gripper end. At the initial pose the rope lies
     straight along +x: link i spans x in [0.05 i, 0.05 (i+1)] m, 1 cm above the table top. -->
<mujoco model="rope">
  <!-- 4 ms steps, 5 per 20 ms control step (the rope task's ControlConfig): the rope on the
       table moves like at 2 ms (within 1 cm over 200 control steps) at half the cost. -->
  <option timestep="0.004" integrator="implicitfast"/>
  <default>
    <joint type="ball" damping="0.002" armature="0.0001"/>
    <geom type="capsule" size="0.01" density="600" friction="0.8 0.005 0.0001" rgba="0.85 0.45 0.2 1"/>
    <site size="0.004" rgba="1 1 0 1"/>
  </default>
  <worldbody>
    <geom name="table" type="plane" size="1 1 0.05" rgba="0.6 0.6 0.55 1"/>
    <light pos="0.25 0 1.5" dir="0 0 -1"/>
    <body name="link0" pos="0 0 0.01">
      <joint name="j0"/>
      <geom name="g0" fromto="0 0 0 0.05 0 0"/>
      <site name="k0" pos="0.025 0 0"/>
      <body name="link1" pos="0.05 0 0">
        <joint name="j1"/>
        <geom name="g1" fromto="0 0 0 0.05 0 0"/>
        <site name="k1" pos="0.025 0 0"/>
        <body name="link2" pos="0.05 0 0">
          <joint name="j2"/>
          <geom name="g2" fromto="0 0 0 0.05 0 0"/>
          <site name="k2" pos="0.025 0 0"/>
          <body name="link3" pos="0.05 0 0">
            <joint name="j3"/>
            <geom name="g3" fromto="0 0 0 0.05 0 0"/>
            <site name="k3" pos="0.025 0 0"/>
            <body name="link4" pos="0.05 0 0">
              <joint name="j4"/>
              <geom name="g4" fromto="0 0 0 0.05 0 0"/>
              <site name="k4" pos="0.025 0 0"/>
              <body name="link5" pos="0.05 0 0">
                <joint name="j5"/>
                <geom name="g5" fromto="0 0 0 0.05 0 0"/>
                <site name="k5" pos="0.025 0 0"/>
                <body name="link6" pos="0.05 0 0">
                  <joint name="j6"/>
                  <geom name="g6" fromto="0 0 0 0.05 0 0"/>
                  <site name="k6" pos="0.025 0 0"/>
                  <body name="link7" pos="0.05 0 0">
                    <joint name="j7"/>
                    <geom name="g7" fromto="0 0 0 0.05 0 0"/>
                    <site name="k7" pos="0.025 0 0"/>
                    <body name="link8" pos="0.05 0 0">
                      <joint name="j8"/>
                      <geom name="g8" fromto="0 0 0 0.05 0 0"/>
                      <site name="k8" pos="0.025 0 0"/>
                      <body name="link9" pos="0.05 0 0">
                        <joint name="j9"/>
                        <geom name="g9" fromto="0 0 0 0.05 0 0"/>
                        <site name="k9" pos="0.025 0 0"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="gripper" mocap="true" pos="0.5 0 0.01">
      <geom type="sphere" size="0.015" contype="0" conaffinity="0" rgba="0.2 0.6 0.9 0.5"/>
    </body>
  </worldbody>
  <equality>
    <connect body1="link9" body2="gripper" anchor="0.05 0 0"/>
  </equality>
</mujoco>
