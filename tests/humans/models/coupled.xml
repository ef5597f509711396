<mujoco model="coupled">
  <worldbody>
    <body name="a"><joint name="j1" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
      <body name="b" pos="0.3 0 0"><joint name="j2" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/></body>
    </body>
  </worldbody>
  <equality><joint joint1="j1" joint2="j2" polycoef="0 1 0 0 0"/></equality>
</mujoco>
