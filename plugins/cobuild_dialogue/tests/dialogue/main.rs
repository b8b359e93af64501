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
mod robots;
mod spanish;
mod trade;
mod transcript;
mod words;
