//! The tests of `cobuild_dialogue`: the words, the composer, the offline engine,
//! the approval state machine, and the scripted cases (the shared samples and our
//! own) through the same harness as `cobuild eval`; the LLM client against a
//! scripted server (faults) and against llama.cpp's real server (`llama`).

mod cases;
mod composer;
mod conversation;
mod sequence;
mod llama;
mod llm;
use cobuild_testkit::mock_llm as mock;
mod plugin;
mod questions;
mod robots;
mod spanish;
mod stop;
mod trade;
mod transcript;
mod words;

/// What a session does when the robot reports `task` done: installs it in
/// the site's task state (the one copy), then tells the conversation.
pub fn done(state: &mut cobuild_task::TaskState, c: &mut cobuild_dialogue::conversation::Conversation, task: &cobuild_task::Task) {
    state.install(task).expect("the guard accepted the task; it installs");
    c.completed(task);
}

/// The drywall lab's task state (the session's part, played by the test)
/// and a conversation about it.
pub fn conv() -> (cobuild_task::TaskState, cobuild_dialogue::conversation::Conversation) {
    let s = cobuild_task::TaskState::new(cobuild_task::Site::drywall_lab());
    let c = cobuild_dialogue::conversation::Conversation::new(s.site());
    (s, c)
}
