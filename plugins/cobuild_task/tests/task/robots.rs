//! Several robots on one site: the guard gives each task to the robot the
//! worker named, else to the nearest that reaches both ends and carries the
//! panel, and refuses what none can do, naming those that would.

use cobuild_task::{
    Carrier, Reach, Reason, RejectionKind, ReasonWords, Site, SiteRobot, TaskRequest, TaskState,
};

/// The lab's wall with two robots on tracks, 1.35 m out from the wall: robot1
/// along its left half, robot2 along its right, each reaching 1.9 m from its
/// track.
fn two_robots(payloads: [Option<f64>; 2]) -> TaskState {
    let robot = |name: &str, from: f64, to: f64, payload: Option<f64>| SiteRobot {
        name: name.into(),
        reach: Some(Reach { from: [from, -1.35, 0.5], to: [to, -1.35, 0.5], radius: 1.9 }),
        carrier: payload.map(|kg| Carrier { robot: name.into(), payload_kg: kg, others: Vec::new() }),
    };
    TaskState::new(Site::drywall_lab()).with_robots(vec![
        robot("robot1", -0.5, 2.2, payloads[0]),
        robot("robot2", 2.6, 5.3, payloads[1]),
    ])
}

fn told(state: &TaskState, r: &cobuild_task::Rejection) -> String {
    r.told(&ReasonWords::on(state.site().trade()))
}

#[test]
fn each_task_goes_to_the_named_robot_else_the_nearest_that_reaches_it() {
    let state = two_robots([None, None]);
    let robot = |req: TaskRequest| state.propose(&req).unwrap_or_else(|r| panic!("{r}")).robot;
    // Only robot1 reaches the left end, only robot2 the right.
    assert_eq!(robot(TaskRequest::new("501", "602")).as_deref(), Some("robot1"));
    assert_eq!(robot(TaskRequest::new("503", "608")).as_deref(), Some("robot2"));
    assert_eq!(robot(TaskRequest::new("504", "606")).as_deref(), Some("robot2"));
    // Both reach 502 and stud 604; robot1 is nearer.
    assert_eq!(robot(TaskRequest::new("502", "604")).as_deref(), Some("robot1"));
    // Named, the other one does it (any case).
    assert_eq!(robot(TaskRequest::new("502", "604").by(Some("Robot2".into()))).as_deref(), Some("robot2"));
}

#[test]
fn a_named_robot_that_does_not_reach_or_does_not_exist_is_refused_naming_the_ones_that_would() {
    let state = two_robots([None, None]);
    let r = state.propose(&TaskRequest::new("501", "602").by(Some("robot2".into()))).unwrap_err();
    assert_eq!(r.kind(), RejectionKind::OutOfReach);
    assert_eq!(told(&state, &r), "Robot2 can't reach both panel 501 and stud 602. Robot1 can.");
    let r = state.propose(&TaskRequest::new("501", "602").by(Some("robot3".into()))).unwrap_err();
    assert_eq!(r.kind(), RejectionKind::NoSuchRobot);
    assert_eq!(told(&state, &r), "There is no robot called robot3 on this site; its robots: robot1, robot2.");
    // The site's own checks come first.
    let r = state.propose(&TaskRequest::new("501", "606").by(Some("robot3".into()))).unwrap_err();
    assert_eq!(r.kind(), RejectionKind::MismatchedPairing);
    // A robot that reaches nothing of the lab: none named, none can.
    let far = TaskState::new(Site::drywall_lab()).with_robots(vec![
        SiteRobot { reach: Some(Reach { from: [20.0, 0.0, 0.0], to: [20.0, 0.0, 0.0], radius: 1.0 }), ..SiteRobot::named("a") },
        SiteRobot { reach: Some(Reach { from: [-20.0, 0.0, 0.0], to: [-20.0, 0.0, 0.0], radius: 1.0 }), ..SiteRobot::named("b") },
    ]);
    let r = far.propose(&TaskRequest::new("501", "602")).unwrap_err();
    let Reason::OutOfReach { robots, would_do, .. } = &r.reason else { panic!("{r}") };
    assert_eq!((robots.as_slice(), would_do.len()), (["a".to_string(), "b".to_string()].as_slice(), 0));
    assert_eq!(told(&far, &r), "A or b can't reach both panel 501 and stud 602.");
}

#[test]
fn with_one_robot_reach_is_left_to_its_planner_and_every_task_is_its() {
    let state = TaskState::new(Site::drywall_lab()).with_robots(vec![SiteRobot {
        reach: Some(Reach { from: [20.0, 0.0, 0.0], to: [20.0, 0.0, 0.0], radius: 1.0 }),
        ..SiteRobot::named("robot")
    }]);
    let p = state.propose(&TaskRequest::new("501", "602")).unwrap_or_else(|r| panic!("{r}"));
    assert_eq!(p.robot.as_deref(), Some("robot"));
    // A site without robots listed proposes for none.
    let p = TaskState::new(Site::drywall_lab()).propose(&TaskRequest::new("501", "602")).unwrap();
    assert_eq!(p.robot, None);
}

#[test]
fn a_panel_goes_to_a_robot_that_can_carry_it_and_a_named_one_that_cant_is_refused() {
    // 502 weighs about 24.5 kg: robot1 is nearer but may carry 12.5.
    let state = two_robots([Some(12.5), Some(30.0)]);
    let p = state.propose(&TaskRequest::new("502", "604")).unwrap_or_else(|r| panic!("{r}"));
    assert_eq!(p.robot.as_deref(), Some("robot2"));
    let r = state.propose(&TaskRequest::new("502", "604").by(Some("robot1".into()))).unwrap_err();
    assert_eq!(r.kind(), RejectionKind::BeyondPayload, "{r}");
    assert!(told(&state, &r).contains("more than robot1 can carry (12.5 kg)"), "{r}");
    // The small panel (12.2 kg) still goes to the nearer one.
    let p = state.propose(&TaskRequest::new("504", "606")).unwrap_or_else(|r| panic!("{r}"));
    assert_eq!(p.robot.as_deref(), Some("robot2"));
}

#[test]
fn the_reach_is_a_capsule_around_the_bases_path() {
    let r = Reach { from: [0.0, 0.0, 0.0], to: [2.0, 0.0, 0.0], radius: 1.0 };
    assert!(r.reaches([1.0, 0.9, 0.0]));
    assert!(r.reaches([2.5, 0.0, 0.5]));
    assert!(!r.reaches([3.1, 0.0, 0.0]));
    assert!((r.distance([4.0, 0.0, 0.0]) - 2.0).abs() < 1e-12);
    let point = Reach { to: r.from, ..r };
    assert!((point.distance([0.0, 3.0, 4.0]) - 5.0).abs() < 1e-12);
}
