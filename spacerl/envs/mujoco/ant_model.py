"""The rllab ant's MuJoCo model (docs/specification.md §5.2): :data:`ANT_XML`, the arena's walls
(:func:`ant_xml`) and the start pose :data:`INIT_QPOS`; :mod:`spacerl.envs.mujoco.ant` says how
it was written.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ANT_XML", "INIT_QPOS", "ant_xml"]

#: The rllab ant (docs/specification.md §5.2). The legs, their joints and the actuator order follow rllab's
#: ``ant.xml``; the ``follow`` camera tracks the torso's subtree centre of mass from behind.
ANT_XML = """
<mujoco model="ant">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.02" integrator="RK4"/>
  <visual>
    <global offwidth="1024" offheight="1024"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>
  <default>
    <joint limited="true" armature="1" damping="1"/>
    <geom condim="3" conaffinity="0" friction="1 0.5 0.5" margin="0.01" solref="0.02 1"
          solimp="0.8 0.8 0.01" density="5" rgba="0.8 0.6 0.4 1"/>
    <motor ctrllimited="true" ctrlrange="-150 150" gear="1"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="64" height="64"
             rgb1="0.25 0.27 0.3" rgb2="0.33 0.35 0.38"/>
    <material name="floor" texture="grid" texrepeat="40 40"/>
  </asset>
  <worldbody>
    <light directional="true" pos="0 0 30" dir="0 0 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="0 0 0" size="40 40 40" conaffinity="1"
          material="floor" rgba="1 1 1 1"/>
    <body name="torso" pos="0 0 0.55">
      <camera name="follow" mode="trackcom" pos="0 -7 6" xyaxes="1 0 0 0 0.65 0.76"/>
      <joint name="root" type="free" limited="false" armature="0" damping="0" margin="0.01"/>
      <geom name="torso_geom" type="sphere" size="0.25" pos="0 0 0" rgba="0.2 0.45 0.9 1"/>
      <body name="front_left_leg" pos="0 0 0">
        <geom name="aux_1_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0"/>
        <body name="aux_1" pos="0.2 0.2 0">
          <joint name="hip_1" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="left_leg_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0"/>
          <body name="front_left_foot" pos="0.2 0.2 0">
            <joint name="ankle_1" type="hinge" axis="-1 1 0" range="30 70"/>
            <geom name="left_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 0.4 0.4 0"/>
          </body>
        </body>
      </body>
      <body name="front_right_leg" pos="0 0 0">
        <geom name="aux_2_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0"/>
        <body name="aux_2" pos="-0.2 0.2 0">
          <joint name="hip_2" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="right_leg_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0"/>
          <body name="front_right_foot" pos="-0.2 0.2 0">
            <joint name="ankle_2" type="hinge" axis="1 1 0" range="-70 -30"/>
            <geom name="right_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 -0.4 0.4 0"/>
          </body>
        </body>
      </body>
      <body name="back_leg" pos="0 0 0">
        <geom name="aux_3_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0"/>
        <body name="aux_3" pos="-0.2 -0.2 0">
          <joint name="hip_3" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="back_leg_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0"/>
          <body name="back_left_foot" pos="-0.2 -0.2 0">
            <joint name="ankle_3" type="hinge" axis="-1 1 0" range="-70 -30"/>
            <geom name="third_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 -0.4 -0.4 0"/>
          </body>
        </body>
      </body>
      <body name="right_back_leg" pos="0 0 0">
        <geom name="aux_4_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0"/>
        <body name="aux_4" pos="0.2 -0.2 0">
          <joint name="hip_4" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="rightback_leg_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0"/>
          <body name="back_right_foot" pos="0.2 -0.2 0">
            <joint name="ankle_4" type="hinge" axis="1 1 0" range="30 70"/>
            <geom name="fourth_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 0.4 -0.4 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="hip_4" joint="hip_4"/>
    <motor name="ankle_4" joint="ankle_4"/>
    <motor name="hip_1" joint="hip_1"/>
    <motor name="ankle_1" joint="ankle_1"/>
    <motor name="hip_2" joint="hip_2"/>
    <motor name="ankle_2" joint="ankle_2"/>
    <motor name="hip_3" joint="hip_3"/>
    <motor name="ankle_3" joint="ankle_3"/>
  </actuator>
  <sensor>
    <subtreecom name="torso_com" body="torso"/>
    <subtreelinvel name="torso_com_vel" body="torso"/>
  </sensor>
  <keyframe>
    <key name="init" qpos="0 0 0.55 1 0 0 0 0 1 0 -1 0 -1 0 1"/>
  </keyframe>
</mujoco>
"""



def ant_xml(walls: float | None = None) -> str:
    """:data:`ANT_XML`, with four walls around the arena when ``walls`` is given (gather).

    The walls are planes at x = ±walls and y = ±walls facing the arena (docs/specification.md §5.4: walls at ±7);
    the ant collides with them (conaffinity 1). rllab's GatherEnv builds them as boxes instead
    (0.5 thick, centred at ±7), which here cost 40 % more per physics step in broad-phase
    collision for the same effect: an ant cannot leave the arena.
    """
    if walls is None:
        return ANT_XML
    w = float(walls)
    if not (math.isfinite(w) and w > 1.0):
        raise ValueError(f"walls must be a distance greater than 1, got {walls!r}")
    attrs = 'type="plane" conaffinity="1" condim="3" rgba="0.8 0.9 0.8 1"'
    # a plane's size is its drawn half-extent in its own frame; zaxis is its inward normal
    geoms = "".join(
        f'\n    <geom name="{name}" {attrs} pos="{x:g} {y:g} 0" zaxis="{nx:g} {ny:g} 0" size="{sx:g} {sy:g} 1"/>'
        for name, x, y, nx, ny, sx, sy in (
            ("wall_south", 0.0, -w, 0.0, 1.0, w, 1.0),
            ("wall_north", 0.0, w, 0.0, -1.0, w, 1.0),
            ("wall_west", -w, 0.0, 1.0, 0.0, 1.0, w),
            ("wall_east", w, 0.0, -1.0, 0.0, 1.0, w),
        )
    )
    anchor = '\n    <body name="torso"'
    return ANT_XML.replace(anchor, geoms + anchor, 1)


#: rllab's ``init_qpos``: torso at z = 0.55, identity orientation, hips 0, ankles ±1 rad.
INIT_QPOS = np.array([0.0, 0.0, 0.55, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])
