<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ros_fdsmc</name>
  <version>0.1.0</version>
  <description>
    Fractional dynamic sliding mode control (FDSMC) of delay-chaotic two-link pneumatic robots,
    as a ROS 2 Jazzy node graph in Python: reference simulation, node graph, rosbag2 (MCAP)
    recorder and analysis.
  </description>
  <maintainer email="maintainers@users.noreply.rosfdsmc.example">ros_fdsmc maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS 2 packages the nodes use (pyproject.toml names their PyPI builds ros-jazzy-*) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rmw_fastrtps_cpp</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- Python libraries (rosdep keys); rosbags, mcap and numba have no rosdep key:
       `pip install rosbags mcap numba` (pyproject.toml lists the versions) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
