//! The tests of `cobuild_dialogue`: the words, the composer, the offline engine,
//! the approval state machine, and the scripted cases (the shared samples and our
//! own) through the same harness as `cobuild eval`.

mod cases;
mod composer;
mod conversation;
mod llm;
mod mock;
mod plugin;
mod transcript;
mod words;
