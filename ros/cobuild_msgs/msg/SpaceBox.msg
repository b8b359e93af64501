# A box of space on the site, axis-aligned in the site's frame ("world": z up,
# metres): part of what a robot's motion sweeps.
geometry_msgs/Point min
geometry_msgs/Point max
