<?xml version="1.0" encoding="UTF-8"?>
<!-- The controller and the simulator of package smcspo, as `ros2 launch smcspo smcspo.launch.xml`
     (ROS 2 Jazzy or later). Both read params/ros_params.yaml; the arguments below override it.
       ros2 launch smcspo smcspo.launch.xml scenario:=III      (or scenario:=baxter)
       ros2 launch smcspo smcspo.launch.xml sim:=false   (controller only, e.g. on real hardware)
       ros2 launch smcspo smcspo.launch.xml mode:=observe plant_controller:=pd_gravity
         (the simulator's own controller drives, ours only estimates)
       ros2 launch smcspo smcspo.launch.xml sim_params_file:=<share>/params/plants/plant_error.yaml
         (a plant that is not the model: docs/plants.md)
     Topics are relative: push a namespace with `<push_ros_namespace>` / remap as usual. -->
<launch>
  <arg name="scenario" default="IV" description="preset (params/scenarios/: I..IV, baxter) or a YAML path (both nodes)"/>
  <arg name="mode" default="control" description="controller: control (SMCSPO drives) | observe (estimates only, from joint_states efforts)"/>
  <arg name="sim_mode" default="realtime" description="simulator: realtime | lockstep"/>
  <arg name="plant_controller" default="none" description="simulator's built-in controller: none | pd_gravity | computed_torque"/>
  <arg name="sim" default="true" description="start the simulator dual_arm_sim"/>
  <arg name="params_file" default="$(find-pkg-share smcspo)/params/ros_params.yaml"
       description="ROS 2 params file for both nodes"/>
  <arg name="robot_description_file" default=""
       description="URDF; empty: the scenario's robot (with no arms given; else /robot_description)"/>
  <arg name="control_params_file" default="$(find-pkg-share smcspo)/params/control.yaml"
       description="the controller's control: YAML (gains, compensation, detection, jump rejection)"/>
  <arg name="sim_params_file" default="$(find-pkg-share smcspo)/params/sim.yaml"
       description="the simulator's sim: YAML, e.g. params/plants/plant_error.yaml of the package"/>
  <arg name="log_level" default="info" description="debug | info | warn | error"/>

  <node pkg="smcspo" exec="smcspo_node" name="smcspo_controller" output="screen"
        ros_args="--log-level $(var log_level)">
    <param from="$(var params_file)"/>
    <param name="scenario" value="$(var scenario)"/>
    <param name="mode" value="$(var mode)"/>
    <param name="robot_description_file" value="$(var robot_description_file)"/>
    <param name="control_params_file" value="$(var control_params_file)"/>
  </node>

  <node pkg="smcspo" exec="dual_arm_sim" name="dual_arm_sim" output="screen"
        if="$(var sim)" ros_args="--log-level $(var log_level)">
    <param from="$(var params_file)"/>
    <param name="scenario" value="$(var scenario)"/>
    <param name="mode" value="$(var sim_mode)"/>
    <param name="plant_controller" value="$(var plant_controller)"/>
    <param name="robot_description_file" value="$(var robot_description_file)"/>
    <param name="sim_params_file" value="$(var sim_params_file)"/>
  </node>
</launch>
