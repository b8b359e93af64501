# The site authority's answer to one SiteRequest, on /cobuild/site/replies
# (reliable, volatile, keep last 50); given only once it is in the journal.
std_msgs/Header header
string worker
uint64 request_id
bool accepted
# Refused for now: another robot's motion sweeps the same space; ask again
# once it is done.
bool wait
# A claim refused because another worker holds the element: who.
string holder
# Why it was refused, in words for the worker.
string reason
