# What is installed on a Cobuild site, published on /cobuild/site_state
# (reliable, transient local, keep last 1: a late joiner gets the latest)
# whenever it changes.

std_msgs/Header header
string site
cobuild_msgs/Installation[] installed
# The tasks under way (one per robot at most).
cobuild_msgs/Installation[] executing
# Who holds which task (from a site authority, which also republishes this
# every second; empty from an app alone).
cobuild_msgs/TaskHold[] held
# Where each worker's robots stand, as their apps last said (from a site
# authority; empty from an app alone).
cobuild_msgs/RobotSpace[] standing
