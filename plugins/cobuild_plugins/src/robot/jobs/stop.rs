//! The Stop key and button (and a stop said): every robot halts, and an
//! approved task not yet started ends there.

use super::*;

/// Stop (the chat's button, its key, "stop" said, both grips in VR): every
/// robot's motion halts (the robot plugin, on [`StopRobot`]; the task ends
/// when it has), and a task approved but not started yet — waiting for its
/// plan or the site authority — is not started: it ends interrupted by the
/// worker, nothing having moved.
pub(super) fn stop_keys(
    keys: Option<Res<ButtonInput<KeyCode>>>,
    mut asks: MessageReader<StopRequested>,
    mut stop: MessageWriter<StopRobot>,
    mut robots: Query<(Entity, &mut RobotJob, &mut RobotLine)>,
    mut ended: MessageWriter<TaskEnded>,
    site: Res<SiteTasks>,
    words: Res<RobotWords>,
) {
    let key = keys.is_some_and(|k| k.just_pressed(STOP_KEY));
    if !key && asks.read().count() == 0 {
        return;
    }
    stop.write(StopRobot(None));
    let trade = site.site().trade();
    for (robot, mut job, line) in &mut robots {
        let Some(task) = job.approved.take() else { continue };
        let target = if job.holding.as_deref() == Some(task.target.as_str()) { TargetAfter::Held } else { TargetAfter::Untouched };
        let end = TaskEnd::Interrupted { cause: InterruptCause::Worker, motion: MotionStop { during: None, target } };
        info!("robot: {task} stopped before it started");
        say_stopped(line, &words, trade, &task, &end);
        ended.write(TaskEnded { task, robot: Some(robot), end });
    }
}

/// A stopped task's line: "Stopped: " and why, as its end tells it.
pub(super) fn say_stopped(line: Mut<RobotLine>, words: &RobotWords, trade: &cobuild_task::Trade, task: &Task, end: &TaskEnd) {
    let reason = end.told(task, &words.ends, trade).unwrap_or_default();
    RobotLine::say(line, words.say(&words.stopped, task, trade, &[("reason", &reason)]));
}
