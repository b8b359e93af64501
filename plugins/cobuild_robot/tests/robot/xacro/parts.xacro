<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="gear" params="teeth">
    <link name="gear_${teeth}"/>
  </xacro:macro>
  <xacro:include filename="wheel.xacro" ns="parts"/>
</robot>
