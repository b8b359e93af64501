# One event of the site's task log, from the site authority, on
# /cobuild/site/events (reliable, transient local, keep last 100: a late
# joiner gets the last hundred, oldest first), once it is in the authority's
# journal.
std_msgs/Header header
# The journal's number for it: counts up; a reader that sees a gap missed some.
int64 seq
# approved, started, completed, failed or interrupted.
string kind
string target_id
string destination_id
# The worker whose app asked, and its robot (kept in the authority's journal,
# so the same when a restarted authority publishes it again; a task it closes
# on restart carries its last event's). Empty only in journals written before
# it kept them.
string worker
string robot
# In words: to whom it was given, who installed it, why it failed or stopped.
string detail
