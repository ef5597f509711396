<mujoco model="mjcf_arm_radian">
  <!-- The same arm in radians: a free root, a body with two joints off its origin, hinge references,
       euler orientations, default-class masses, inertia from geoms, sites and passive springs. -->
  <compiler angle="radian" inertiafromgeom="auto"/>
  <option gravity="0.3 -0.2 -9.7"/>
  <default>
    <geom type="capsule" size="0.03" density="1100"/>
    <default class="heavy"><geom mass="1.7"/></default>
  </default>
  <worldbody>
    <body name="trunk" pos="0.1 0.2 1.0" euler="0.17453292519943295 -0.3490658503988659 0.5235987755982988">
      <freejoint name="root"/>
      <geom type="box" size="0.1 0.15 0.25" class="heavy"/>
      <site name="back" pos="-0.1 0 0.1"/>
      <body name="arm" pos="0 0.2 0.2" euler="0.08726646259971647 0 0.2617993877991494">
        <joint name="sh_z" type="hinge" axis="0 0 1" pos="0.01 0 0.02" ref="0.5235987755982988" stiffness="3" springref="0.17453292519943295" damping="0.2"/>
        <joint name="sh_x" type="hinge" axis="1 0 0" pos="0.0 0.01 0" range="-1.5707963267948966 1.5707963267948966" limited="true"/>
        <geom fromto="0 0 0 0 0 -0.3"/>
        <body name="fore" pos="0 0 -0.3">
          <joint name="el" type="hinge" axis="0 1 0" pos="0 0 0.01" ref="-0.2617993877991494" damping="0.05"/>
          <geom fromto="0 0 0 0 0 -0.25" class="heavy"/>
          <site name="hand" pos="0 0 -0.27" euler="0.3490658503988659 0 0"/>
          <body name="slider" pos="0 0 -0.3">
            <joint name="sl" type="slide" axis="1 0 0" ref="0.02" stiffness="40" springref="0.01"/>
            <inertial pos="0.01 0 0" mass="0.4" diaginertia="0.001 0.002 0.0015"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
