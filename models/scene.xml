<!-- Scene for the BHA twin: the robot (bha.xml, generated) plus floor, light, cameras and markers.
     Hand-written; no physics parameters live here. The trunk stands upright on its base at the origin,
     x3 up as in [paper] Fig. 3. Contacts are disabled in bha.xml: the floor is visual only. -->
<mujoco model="bha scene">
  <include file="bha.xml"/>

  <statistic center="0 0 0.5" extent="1.2"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="120" elevation="-20" offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>

  <default>
    <default class="marker">
      <geom type="sphere" contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" pos="0 0 -0.02" contype="0" conaffinity="0"/>
    <!-- side view along +x2 (the paper's Fig. 3/4a perspective) and a top view (Fig. 4b); both frame the
         whole trunk in every posture of its workspace (|x1|, |x2| < 0.8 m, tested in tests/test_render.py) -->
    <camera name="side" pos="0 -2.8 0.5" xyaxes="1 0 0 0 0 1" fovy="38"/>
    <camera name="top" pos="0 0 3.0" xyaxes="1 0 0 0 1 0" fovy="36"/>
    <!-- markers moved by experiments (mocap): current target x* and the reached position x -->
    <body name="target" mocap="true" pos="0 0 0.9">
      <geom class="marker" name="target_marker" size="0.012" rgba="0.1 0.9 0.1 0.8"/>
    </body>
    <body name="reached" mocap="true" pos="0 0 0.9">
      <geom class="marker" name="reached_marker" size="0.009" rgba="0.9 0.1 0.1 0.8"/>
    </body>
  </worldbody>
</mujoco>
