<!-- jaxstep quadruped: our own 12-DoF robot in the size class of a Unitree Go1.
     Trunk 0.38 x 0.19 x 0.11 m, thigh and calf 0.213 m, about 12.5 kg in total.
     Leg order everywhere in jaxstep: FR, FL, RR, RL.  Joint order per leg: hip abduction (x),
     hip flexion (y), knee (y).  Only the feet and the trunk collide, and only with terrain:
     robot geoms have contype=0 conaffinity=1, terrain geoms contype=1 conaffinity=0. -->
<mujoco model="jaxstep_quadruped">
  <compiler angle="radian" autolimits="true"/>
  <!-- 4 Newton iterations of 4 line-search steps: on CPU MuJoCo the baseline's episodes come out the
       same as with 8/8, and MJX (whose vmapped solver runs until the slowest env converges, and whose
       line search always costs ls_iterations) does about half the work per step. -->
  <option timestep="0.004" iterations="4" ls_iterations="4" integrator="implicitfast">
    <flag eulerdamp="disable"/>
  </option>

  <default>
    <joint damping="4.0" armature="0.01" frictionloss="0.0"/>
    <geom contype="0" conaffinity="0" density="0" rgba="0.25 0.27 0.30 1"/>
    <position kp="300" inheritrange="1"/>
    <default class="abduction">
      <joint axis="1 0 0" range="-0.8 0.8"/>
      <position forcerange="-23.7 23.7"/>
    </default>
    <default class="hip">
      <joint axis="0 1 0" range="-1.0 3.0"/>
      <position forcerange="-23.7 23.7"/>
    </default>
    <default class="knee">
      <joint axis="0 1 0" range="-2.7 -0.6"/>
      <position forcerange="-35.55 35.55"/>
    </default>
    <default class="foot">
      <geom type="sphere" size="0.02" contype="0" conaffinity="1" condim="3" friction="1.0 0.02 0.01"
            priority="1" solref="0.02 1" rgba="0.1 0.1 0.1 1"/>
    </default>
    <default class="foot_sensor_site">
      <site type="sphere" size="0.026" rgba="1 0.4 0 0"/>
    </default>
  </default>

  <worldbody>
    <body name="trunk" pos="0 0 0.29">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="5.0" diaginertia="0.016 0.06 0.07"/>
      <geom name="trunk_visual" type="box" size="0.19 0.095 0.057" rgba="0.85 0.55 0.15 1"/>
      <geom name="trunk_collision" type="capsule" fromto="-0.15 0 0 0.15 0 0" size="0.06"
            contype="0" conaffinity="1" condim="3" rgba="0 0 0 0"/>
      <site name="imu" pos="0 0 0" size="0.01"/>

      <body name="FR_hip" pos="0.1881 -0.04675 0">
        <inertial pos="0 -0.02 0" mass="0.68" diaginertia="0.0005 0.0008 0.0005"/>
        <joint name="FR_hip_x" class="abduction"/>
        <geom type="cylinder" fromto="-0.04 0 0 0.04 0 0" size="0.045"/>
        <body name="FR_thigh" pos="0 -0.08 0">
          <inertial pos="0 0 -0.04" mass="1.0" diaginertia="0.005 0.005 0.001"/>
          <joint name="FR_hip_y" class="hip"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.213" size="0.022" rgba="0.6 0.62 0.65 1"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0 0 -0.1" mass="0.2" diaginertia="0.001 0.001 0.0001"/>
            <joint name="FR_knee" class="knee"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.013"/>
            <geom name="FR_foot" class="foot" pos="0 0 -0.213"/>
            <site name="FR_foot" class="foot_sensor_site" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>

      <body name="FL_hip" pos="0.1881 0.04675 0">
        <inertial pos="0 0.02 0" mass="0.68" diaginertia="0.0005 0.0008 0.0005"/>
        <joint name="FL_hip_x" class="abduction"/>
        <geom type="cylinder" fromto="-0.04 0 0 0.04 0 0" size="0.045"/>
        <body name="FL_thigh" pos="0 0.08 0">
          <inertial pos="0 0 -0.04" mass="1.0" diaginertia="0.005 0.005 0.001"/>
          <joint name="FL_hip_y" class="hip"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.213" size="0.022" rgba="0.6 0.62 0.65 1"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0 0 -0.1" mass="0.2" diaginertia="0.001 0.001 0.0001"/>
            <joint name="FL_knee" class="knee"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.013"/>
            <geom name="FL_foot" class="foot" pos="0 0 -0.213"/>
            <site name="FL_foot" class="foot_sensor_site" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>

      <body name="RR_hip" pos="-0.1881 -0.04675 0">
        <inertial pos="0 -0.02 0" mass="0.68" diaginertia="0.0005 0.0008 0.0005"/>
        <joint name="RR_hip_x" class="abduction"/>
        <geom type="cylinder" fromto="-0.04 0 0 0.04 0 0" size="0.045"/>
        <body name="RR_thigh" pos="0 -0.08 0">
          <inertial pos="0 0 -0.04" mass="1.0" diaginertia="0.005 0.005 0.001"/>
          <joint name="RR_hip_y" class="hip"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.213" size="0.022" rgba="0.6 0.62 0.65 1"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0 0 -0.1" mass="0.2" diaginertia="0.001 0.001 0.0001"/>
            <joint name="RR_knee" class="knee"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.013"/>
            <geom name="RR_foot" class="foot" pos="0 0 -0.213"/>
            <site name="RR_foot" class="foot_sensor_site" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>

      <body name="RL_hip" pos="-0.1881 0.04675 0">
        <inertial pos="0 0.02 0" mass="0.68" diaginertia="0.0005 0.0008 0.0005"/>
        <joint name="RL_hip_x" class="abduction"/>
        <geom type="cylinder" fromto="-0.04 0 0 0.04 0 0" size="0.045"/>
        <body name="RL_thigh" pos="0 0.08 0">
          <inertial pos="0 0 -0.04" mass="1.0" diaginertia="0.005 0.005 0.001"/>
          <joint name="RL_hip_y" class="hip"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.213" size="0.022" rgba="0.6 0.62 0.65 1"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0 0 -0.1" mass="0.2" diaginertia="0.001 0.001 0.0001"/>
            <joint name="RL_knee" class="knee"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.013"/>
            <geom name="RL_foot" class="foot" pos="0 0 -0.213"/>
            <site name="RL_foot" class="foot_sensor_site" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="FR_hip_x" joint="FR_hip_x" class="abduction"/>
    <position name="FR_hip_y" joint="FR_hip_y" class="hip"/>
    <position name="FR_knee" joint="FR_knee" class="knee"/>
    <position name="FL_hip_x" joint="FL_hip_x" class="abduction"/>
    <position name="FL_hip_y" joint="FL_hip_y" class="hip"/>
    <position name="FL_knee" joint="FL_knee" class="knee"/>
    <position name="RR_hip_x" joint="RR_hip_x" class="abduction"/>
    <position name="RR_hip_y" joint="RR_hip_y" class="hip"/>
    <position name="RR_knee" joint="RR_knee" class="knee"/>
    <position name="RL_hip_x" joint="RL_hip_x" class="abduction"/>
    <position name="RL_hip_y" joint="RL_hip_y" class="hip"/>
    <position name="RL_knee" joint="RL_knee" class="knee"/>
  </actuator>

  <sensor>
    <touch name="FR_foot_force" site="FR_foot"/>
    <touch name="FL_foot_force" site="FL_foot"/>
    <touch name="RR_foot_force" site="RR_foot"/>
    <touch name="RL_foot_force" site="RL_foot"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
  </sensor>

  <!-- Standing pose. ctrl: joint targets from jaxstep.kinematics.leg_ik(STANCE) (feet under the hips,
       |y| = 0.13 m, trunk 0.29 m up). qpos: the static equilibrium those targets settle to under
       gravity (position servos sag ~4 mm), moved back to x = 0, so the robot starts at rest.
       tests/test_models.py checks both. -->
  <keyframe>
    <key name="stand" qpos="0 0 0.285714 0.999999 0 -0.00125701 0 -0.01617 0.879501 -1.77758 0.01617 0.879501 -1.77758 -0.0179353 0.879383 -1.78103 0.0179353 0.879383 -1.78103"
         ctrl="-0.012015 0.881357 -1.762713 0.012015 0.881357 -1.762713 -0.012015 0.881357 -1.762713 0.012015 0.881357 -1.762713"/>
  </keyframe>
</mujoco>
