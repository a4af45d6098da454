<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>balance_control</name>
  <version>0.1.0</version>
  <description>SlipGuard balance recovery (seed ch. 6): two-mass LIP, capture-point hybrid recovery control, recovery profiles and the ROKAD knee assist command.</description>
  <maintainer email="dev@slipguard.org">SlipGuard developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>slip_bringup</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>slip_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>rokad_driver</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
