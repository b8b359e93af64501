# Read by features.xacro through xacro.load_yaml.
joint:
  lower: !degrees -90
  upper: !degrees 90.0
  length: !millimeters 250
list: [1, 2.5, three]
plain: 0.125
truthy: yes
