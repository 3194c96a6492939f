<!-- The notebook task: two rigid covers joined by a hinge, open on the floor; a table; three
     box obstacles. The gripper holds the middle of the outer edge of cover A (a point grasp
     through a connect equality), picks the notebook up, lays it on the table and closes it.

     Cover A (the held one) is a free body, 0.14 x 0.20 x 0.008 m; cover B hangs from A's spine
     by the hinge `spine` (angle 0: open flat; -pi: closed, B lying on A; range [-pi, 0]). At
     the initial pose A spans x in [-0.14, 0] and B x in [0, 0.14], both on the floor.
     Keypoints (on each cover's top face at the initial pose): k0..k4 on A, k5..k9 on B; for
     each cover the spine-side corner at -y, the spine-side corner at +y, the outer corner at
     +y, the outer corner at -y, then the centre.
     The table's top is at z = 0.3 over x in [0.35, 0.75], y in [-0.25, 0.25]. The obstacles
     are mocap bodies (fixed during an episode) that the task places from the episode's seed. -->
<mujoco model="notebook">
  <option timestep="0.004" integrator="implicitfast"/>
  <default>
    <geom friction="0.9 0.005 0.0001"/>
    <site size="0.004" rgba="1 1 0 1"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.05" rgba="0.55 0.55 0.5 1"/>
    <geom name="table" type="box" pos="0.55 0 0.15" size="0.2 0.25 0.15" rgba="0.55 0.35 0.2 1"/>
    <light pos="0.3 0 2" dir="0 0 -1"/>
    <body name="cover_a" pos="-0.07 0 0.004">
      <joint name="notebook" type="free" damping="0.05"/>
      <geom name="cover_a" type="box" size="0.07 0.1 0.004" density="600" rgba="0.2 0.4 0.8 1"/>
      <site name="k0" pos="0.07 -0.1 0.004"/>
      <site name="k1" pos="0.07 0.1 0.004"/>
      <site name="k2" pos="-0.07 0.1 0.004"/>
      <site name="k3" pos="-0.07 -0.1 0.004"/>
      <site name="k4" pos="0 0 0.004"/>
      <body name="cover_b" pos="0.07 0 0.004">
        <joint name="spine" type="hinge" axis="0 1 0" range="-180 0" damping="0.0005"/>
        <geom name="cover_b" type="box" pos="0.07 0 -0.004" size="0.07 0.1 0.004" density="600" rgba="0.8 0.3 0.2 1"/>
        <site name="k5" pos="0 -0.1 0"/>
        <site name="k6" pos="0 0.1 0"/>
        <site name="k7" pos="0.14 0.1 0"/>
        <site name="k8" pos="0.14 -0.1 0"/>
        <site name="k9" pos="0.07 0 0"/>
      </body>
    </body>
    <body name="gripper" mocap="true" pos="-0.14 0 0.004">
      <geom type="sphere" size="0.012" contype="0" conaffinity="0" rgba="0.2 0.6 0.9 0.5"/>
    </body>
    <body name="obstacle0" mocap="true" pos="0.2 0.35 0.12">
      <geom type="box" size="0.04 0.04 0.12" rgba="0.3 0.3 0.3 1"/>
    </body>
    <body name="obstacle1" mocap="true" pos="0.2 -0.35 0.12">
      <geom type="box" size="0.04 0.04 0.12" rgba="0.3 0.3 0.3 1"/>
    </body>
    <body name="obstacle2" mocap="true" pos="-0.3 0.3 0.12">
      <geom type="box" size="0.04 0.04 0.12" rgba="0.3 0.3 0.3 1"/>
    </body>
  </worldbody>
  <equality>
    <connect body1="cover_a" body2="gripper" anchor="-0.07 0 0"/>
  </equality>
</mujoco>
