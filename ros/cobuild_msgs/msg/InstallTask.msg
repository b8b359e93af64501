# A drywall task the worker approved in Cobuild, published on /cobuild/task
# (reliable, transient local, keep last 1) as the robot starts it.
#
# Poses are in header.frame_id ("world": the site's frame, z up, metres; the
# frame the robot's base is placed in). Element IDs are the BIM model's
# (the IFC element's Tag, else its GlobalId).

std_msgs/Header header
# The site's name (the IfcSite's, else the project's, else the file's).
string site
# The panel to install, and the stud it goes on.
string target_id
string destination_id
# Where the panel is now.
geometry_msgs/Pose target_pose
# Where it will be once installed.
geometry_msgs/Pose destination_pose
