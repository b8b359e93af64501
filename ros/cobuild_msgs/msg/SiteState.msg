# What is installed on a Cobuild site, published on /cobuild/site_state
# (reliable, transient local, keep last 1: a late joiner gets the latest)
# whenever it changes.

std_msgs/Header header
string site
cobuild_msgs/Installation[] installed
# The task under way, if any (zero or one).
cobuild_msgs/Installation[] executing
