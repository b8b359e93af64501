# One person on the site, as a site's sensors see them (part of People).
# Positions in the site frame ("world": metres, z up, the floor at z = 0).
# The id stays the same while the sensors track the same person.
string id
# The top of the head: Cobuild takes a person seen by head only as a
# floor-to-head capsule of radius 0.25 m.
geometry_msgs/Point head
# The hands, where tracked (empty where not): the intrusion distance C is
# then the hands' (0.2 m), not the head-only 0.85 m.
geometry_msgs/Point[] hands
# When this person was seen, where it is not the message's header.stamp
# (zero: the header's). A site's sensors leave it zero; the site authority's
# relay of the workers' apps (/cobuild/site/workers) stamps each worker.
builtin_interfaces/Time stamp
