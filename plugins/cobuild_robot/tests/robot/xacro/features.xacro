<?xml version="1.0"?>
<!-- The xacro features robot packages use, each once: the robot test expands
     this with Cobuild and with the reference xacro and compares the results. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="features">
  <xacro:arg name="name" default="features"/>
  <xacro:arg name="with_tool" default="true"/>
  <xacro:arg name="scale" default="0.5"/>
  <xacro:include filename="parts.xacro"/>

  <!-- numbers as Python prints them -->
  <xacro:property name="tiny" value="1e-5"/>
  <xacro:property name="later_sum" value="${first + second}"/>
  <xacro:property name="first" value="1"/>
  <xacro:property name="second" value="2.5"/>
  <numbers tiny="${tiny}" big="${1e16}" quarter="${pi/4}" deg="${radians(90)}" int="${2**10}"
           floor="${7//2}" neg="${-7//2}" mod="${-7 % 3}" div="${1/3}" round="${round(2.675, 2)}"
           lazy="${later_sum}" float="${float('3')}" int2="${int(3.9)}" abs="${python.abs(-2)}"
           minmax="${min(3, 1, 2)} ${max([4, 9, 2])}" sqrt="${math.sqrt(2)}" atan2="${atan2(1, -1)}"
           scaled="${$(arg scale) * 3}" cmp="${1 &lt; 2 &lt;= 2}" />

  <!-- strings, conditions, containers -->
  <xacro:property name="prefix" value=""/>
  <xacro:property name="xyz" value="0.1 0.2 0.3"/>
  <strings joined="${prefix + '_' if prefix else 'none'}" second="${xyz.split(' ')[1]}"
           contains="${'y' in 'xyz'}" not_in="${'q' not in 'xyz'}" upper="${'ab'.upper()}"
           len="${len([1, 2, 3])}" list="${[1, 2.0, 'a']}" dict="${dict(a=1, b='x')}"
           slice="${'abcdef'[1:3]}" last="${[1, 2, 3][-1]}" escaped="$${not evaluated}"
           quoted="${'it''s'}" ternary_chain="${'a' if 0 else 'b' if 1 else 'c'}" />

  <!-- YAML with units and dotted access -->
  <xacro:property name="cfg" value="${xacro.load_yaml('params.yaml')}"/>
  <yaml lower="${cfg['joint']['lower']}" upper="${cfg.joint.upper}" len="${cfg.joint.length}"
        list="${cfg.list[1]}" plain="${cfg.plain}" yes="${cfg.truthy}" has="${'joint' in cfg}"/>

  <!-- macros: defaults, forwarding, blocks, recursion, scopes -->
  <xacro:property name="material" value="grey"/>
  <xacro:macro name="part" params="name size:=1 material:=^ *origin **extra">
    <link name="${name}">
      <visual>
        <xacro:insert_block name="origin"/>
        <geometry><box size="${size} ${size*2} ${size*3}"/></geometry>
        <material name="${material}"/>
      </visual>
      <xacro:insert_block name="extra"/>
    </link>
  </xacro:macro>
  <xacro:part name="base">
    <origin xyz="0 0 0" rpy="0 0 ${pi/2}"/>
    <extra><inertial><mass value="${2*3}"/></inertial></extra>
  </xacro:part>
  <xacro:part name="arm" size="0.25" material="blue">
    <origin xyz="${xyz}" rpy="0 0 0"/>
    <extra/>
  </xacro:part>

  <xacro:macro name="chain" params="i n">
    <link name="segment_${i}"/>
    <xacro:if value="${i &lt; n}">
      <xacro:chain i="${i+1}" n="${n}"/>
    </xacro:if>
  </xacro:macro>
  <xacro:chain i="1" n="3"/>

  <xacro:macro name="set_color" params="c">
    <xacro:property name="chosen_color" value="${c}" scope="parent"/>
  </xacro:macro>
  <xacro:set_color c="red"/>
  <color value="${chosen_color}"/>

  <xacro:property name="body">
    <collision><geometry><sphere radius="0.1"/></geometry></collision>
  </xacro:property>
  <link name="with_block"><xacro:insert_block name="body"/></link>

  <xacro:if value="$(arg with_tool)">
    <link name="tool"/>
  </xacro:if>
  <xacro:unless value="$(arg with_tool)">
    <link name="no_tool"/>
  </xacro:unless>

  <xacro:element xacro:name="${'jo' + 'int'}" name="dynamic" type="fixed">
    <xacro:attribute name="note" value="n${1+1}"/>
  </xacro:element>
  <xacro:call macro="${'gear'}" teeth="12"/>
  <xacro:parts.wheel radius="0.3"/>
  <text arg="$(arg name)">ratio ${1/4} of ${xyz}</text>
</robot>
