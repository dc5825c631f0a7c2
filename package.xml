<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>slipctl</name>
  <version>0.1.0</version>
  <description>
    Slip-ratio-coordinated control for planetary rovers on deformable rough terrain
    (Ding, Gao, Deng, Liu): terramechanics wheel-soil model, quasi-static slip
    optimisation, controller nodes (slip estimation, inverse kinematics, PID velocity
    compensation, wheel command mux), a pybullet + terramechanics simulator bridge,
    and MCAP recording/replay/inspection tools.
  </description>
  <maintainer email="dev@slipctl.invalid">slipctl developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>xacro</exec_depend>
  <!-- pybullet and mcap have no rosdep keys: pip (requirements.txt) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
