<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="width" value="0.05"/>
  <xacro:macro name="wheel" params="radius">
    <link name="wheel"><visual><geometry><cylinder radius="${radius}" length="${width}"/></geometry></visual></link>
  </xacro:macro>
</robot>
