# One panel on its stud.
string target_id
string destination_id
