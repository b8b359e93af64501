//! The robot on the built-in drywall site: every valid task planned and checked
//! independently, and whole sessions played headless (approve → motion →
//! installed; Stop → interrupted).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use cobuild::config::Config;
use cobuild::desktop::{AppJournal, ScriptedMessages, SessionPlugin};
use cobuild::robot::{self as app_robot, SiteObstacles};
use cobuild::scene::SiteModel;
use cobuild_dialogue::conversation::Conversation;
use cobuild_dialogue::prelude::*;
use cobuild_robot::collision::{CollisionModel, Obstacle};
use cobuild_robot::kinematics::Kinematics;
use cobuild_robot::model::RobotModel;
use cobuild_robot::nalgebra as na;
use cobuild_robot::plan::{PlanSettings, plan_pick_place};
use cobuild_robot::prelude::*;
use cobuild_task::{EventKind, Journal, Site, Task, TaskRequest, TaskState};
use cobuild_testkit::Headless;

struct Lab {
    site: Site,
    fixed: Vec<Obstacle>,
}

fn lab() -> Lab {
    let loaded = cobuild::load_site(&Config::default()).unwrap();
    let fixed = app_robot::static_obstacles(&loaded.site, loaded.bim.as_ref());
    Lab {
        site: loaded.site,
        fixed,
    }
}

fn valid_tasks(site: &Site, state: &TaskState) -> Vec<Task> {
    let mut out = Vec::new();
    for t in site.targets() {
        for d in site.destinations() {
            let req = TaskRequest::new(t.id.clone(), d.id.clone());
            if state.propose(&req).is_ok() {
                out.push(Task {
                    target: t.id.clone(),
                    destination: d.id.clone(),
                });
            }
        }
    }
    out
}

#[test]
fn the_track_runs_along_the_wall_between_wall_and_rack() {
    let lab = lab();
    let base = app_robot::robot_base_for(&lab.site);
    let p = base.translation.vector;
    assert!((p.y + app_robot::TRACK_FROM_WALL).abs() < 1e-9, "{p}");
    assert!(p.x < 0.0, "the track starts before the first stud: {p}");
    assert!(base.rotation.angle() < 1e-9, "the track runs along +x");
    // The rack is beyond the track from the wall.
    assert!(lab.site.targets().iter().all(|t| t.pose.translation[1] < p.y));
}

/// Every valid drywall task plans; every state of the timed trajectory, sampled
/// at 5 mm, is free of the site; the panel ends at its destination.
#[test]
fn every_valid_drywall_task_plans_collision_free_and_ends_on_its_stud() {
    let lab = lab();
    let model = RobotModel::built_in().unwrap();
    let base = app_robot::robot_base_for(&lab.site);
    let kin = Kinematics::new(&model, base);
    let col = CollisionModel::new(&model, &kin);
    let state = TaskState::new(lab.site.clone());
    let tasks = valid_tasks(&lab.site, &state);
    assert_eq!(tasks.len(), 10, "three 4x8 panels × three 4x8 areas, one 4x4 for one: {tasks:?}");
    let mut times = Vec::new();
    for task in &tasks {
        let pp = app_robot::pick_place(&lab.site, &state, task).unwrap();
        let mut obstacles = lab.fixed.clone();
        obstacles.extend(app_robot::panel_obstacles(&lab.site, &state));
        let plan = plan_pick_place(
            &model,
            &kin,
            &col,
            &app_robot::BUILT_IN_HOME,
            &pp,
            &obstacles,
            &PlanSettings::default(),
        )
        .unwrap_or_else(|e| panic!("{task}: {e}"));
        times.push(plan.stats.planning_time);

        // The panel ends within 2 mm and 0.5° of its destination pose.
        let err = plan.final_object_pose.inverse() * pp.place;
        let d = err.translation.vector.norm();
        let a = err.rotation.angle().to_degrees();
        assert!(d < 0.002 && a < 0.5, "{task}: off by {:.2} mm, {a:.3}°", d * 1e3);

        // Independent check: the timed trajectory at a finer step than the
        // planner's 2 cm, with the panel where the gripper events put it.
        let traj = &plan.trajectory;
        let held = pp.attached();
        let others: Vec<Obstacle> = obstacles.iter().filter(|o| o.id != pp.object).cloned().collect();
        let mut placed = others.clone();
        placed.push(pp.obstacle_at(&pp.place));
        let attach = traj.events[0].0;
        let release = traj.events[1].0;
        let dt = 0.002;
        let mut t = 0.0;
        let mut prev_tool = kin.tool_pose(&traj.sample(0.0).unwrap().0);
        let mut max_step = 0.0f64;
        while t <= traj.duration() {
            let (q, qd) = traj.sample(t).unwrap();
            for (j, v) in qd.iter().enumerate() {
                assert!(v.abs() <= kin.velocity[j] + 1e-6, "{task}: joint {j} at {v} rad/s at t={t}");
            }
            let hit = if t < attach - 1e-9 {
                // Only the gripper, only while descending, touches the panel.
                let gripping = traj.phase_at(t) == Some(Phase::Descend);
                col.check(&kin, &q, &obstacles, None, gripping.then_some(pp.object.as_str()))
            } else if t <= release + 1e-9 {
                col.check(&kin, &q, &others, Some(&held), None)
            } else {
                col.check(&kin, &q, &placed, None, Some(&pp.object))
            };
            assert!(hit.is_none(), "{task}: at t = {t:.3} s: {}", hit.unwrap());
            let tool = kin.tool_pose(&q);
            max_step = max_step.max((tool.translation.vector - prev_tool.translation.vector).norm());
            prev_tool = tool;
            t += dt;
        }
        assert!(max_step < 0.005, "{task}: the check stepped {max_step} m");
    }
    times.sort();
    let median = times[times.len() / 2];
    eprintln!("drywall plans: median {median:?}, max {:?}", times.last().unwrap());
}
