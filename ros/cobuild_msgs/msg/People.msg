# The people a site's sensors see, on /cobuild/site/people (the site's ROS
# domain; best effort or reliable, volatile). Published whole at the
# sensors' rate (10 Hz or more), also when nobody is seen (an empty list):
# Cobuild counts a topic silent for 500 ms (people.stale_remote) as no data,
# and no data stops the robots.
#
# header.stamp: when the sensors saw them (the age of the data grows the
# separation Cobuild keeps); header.frame_id: "world", Cobuild's site frame
# as on its other topics (metres, z up, the floor at z = 0; no other taken).
# A message with an empty or repeated id, no stamp or a position that is not
# finite is dropped (it does not count as heard).
std_msgs/Header header
# Everyone seen; a person missing from the list has left the sensors' view.
Person[] people
