<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>amb_analysis</name>
  <version>0.1.0</version>
  <description>Closed-loop state matrix and analyses (Campbell diagram, decay rates, root locus, unbalance and static response, sensitivity), rerun views, the analysis node and the orbit viewer.</description>
  <maintainer email="maintainers@amb-twin.invalid">AMB twin maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>amb_model</exec_depend>
  <exec_depend>amb_controller</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
