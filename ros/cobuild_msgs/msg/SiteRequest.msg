# A worker's app to the site authority (`cobuild site-server`), on
# /cobuild/site/requests (reliable, volatile, keep last 50). An app sends a
# request again until it is answered on /cobuild/site/replies: the authority
# answers the same request the same way however often it comes.
# CLAIM: may this worker's robot do this task? (sent at Approve)
uint8 CLAIM=1
# START: the robot started it.
uint8 START=2
# COMPLETE: the robot installed it.
uint8 COMPLETE=3
# FAIL: the robot could not do it (detail says why).
uint8 FAIL=4
# INTERRUPT: it was stopped before it ended (detail says why).
uint8 INTERRUPT=5
# HEARTBEAT: the app is there (every second, one per robot; not answered, no
# task named).
uint8 HEARTBEAT=6
# POSE: where this app's worker is now (people: the worker, by name, with the
# head and the hands where tracked; header.stamp: when seen), ten times a
# second while tracked; people empty: no longer tracked. Not answered; the
# authority relays every worker on /cobuild/site/workers.
uint8 POSE=7
# STOP: this app's worker said "stop" (or pressed Stop): the authority relays
# it on /cobuild/site/stops, and every app holds its robots near that worker
# in a protective stop. Not answered; detail: the words.
uint8 STOP=8

std_msgs/Header header
string worker
# Counts up in each app; the reply names it.
uint64 request_id
uint8 kind
string robot
string target_id
string destination_id
string detail
# CLAIM: the space the robot's motion sweeps (one box per moving part, and
# one around the load), reserved against the other robots' until it ends.
cobuild_msgs/SpaceBox[] swept
# Where the robot stands now (one box per moving part): with each HEARTBEAT
# (one per robot of the app) and with the end of each task (COMPLETE, FAIL,
# INTERRUPT). The other workers' motions may not pass through it.
cobuild_msgs/SpaceBox[] standing
# POSE: this app's worker (one Person, id the worker), or none.
cobuild_msgs/Person[] people
