<!-- Scene for the BHA twin: the robot (bha.xml, generated) plus floor, light, cameras and markers.
     Hand-written; no physics parameters live here. The trunk stands upright on its base at the origin,
     x3 up as in [paper] Fig. 3. Contacts are disabled in bha.xml: the floor is visual only. -->
<mujoco model="bha scene">
  <include file="bha.xml"/>

  <statistic center="0 0 0.5" extent="1.2"/>

  <visual>
    <headlight diffuse="0.55 0.55 0.55" ambient="0.35 0.35 0.35" specular="0 0 0"/>
    <rgba haze="0.85 0.87 0.9 1"/>
    <global azimuth="120" elevation="-20" offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <!-- a light, low-contrast background and floor: the trunk and the markers are what stands out -->
    <texture type="skybox" builtin="gradient" rgb1="0.93 0.94 0.96" rgb2="0.80 0.83 0.87" width="64" height="384"/>
    <texture type="2d" name="floor" builtin="checker" rgb1="0.80 0.81 0.83" rgb2="0.77 0.78 0.80" width="64" height="64"/>
    <!-- texuniform: texrepeat per metre -->
    <material name="floor" texture="floor" texuniform="true" texrepeat="5 5" reflectance="0"/>
  </asset>

  <default>
    <default class="marker">
      <geom type="sphere" contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 -1 3" dir="0 0.3 -1" directional="true" diffuse="0.45 0.45 0.45"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="floor" pos="0 0 -0.02" contype="0" conaffinity="0"/>
    <!-- orthographic views (fovy = the view's height in metres, so a scale bar is exact at every depth):
         the side view along +x2 (x1 right, x3 up; the paper's Fig. 3/4a perspective) and the top view
         (x1 right, x2 up; Fig. 4b). Both frame the whole trunk in every posture of its workspace
         (tested in tests/test_render.py). -->
    <camera name="side" pos="0 -2.8 0.48" xyaxes="1 0 0 0 0 1" projection="orthographic" fovy="1.25"/>
    <camera name="top" pos="0 0 3.0" xyaxes="1 0 0 0 1 0" projection="orthographic" fovy="1.5"/>
    <!-- markers moved by experiments (mocap): current target x* and the reached position x
         (bha.twin.rendering: colours and sizes) -->
    <body name="target" mocap="true" pos="0 0 0.9">
      <geom class="marker" name="target_marker" size="0.025" rgba="0.835 0.369 0 0.6"/>
    </body>
    <body name="reached" mocap="true" pos="0 0 0.9">
      <geom class="marker" name="reached_marker" size="0.02" rgba="0 0.447 0.698 1"/>
    </body>
  </worldbody>
</mujoco>
