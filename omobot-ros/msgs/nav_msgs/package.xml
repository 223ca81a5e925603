<?xml version="1.0"?>
<package format="2">
  <name>nav_msgs</name>
  <version>0.0.0</version>
  <description>Vendored ROS 1 message definitions (BSD, see ../README.md).</description>
  <maintainer email="none@example.invalid">omobot</maintainer>
  <license>BSD</license>
</package>
