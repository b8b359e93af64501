//! This app's worker, to the authority: where they are tracked here (the VR
//! headset registered to the site, a scripted person by the worker's name —
//! never a person this app only hears of from elsewhere), their pose each
//! [`REPORT_PERIOD`], stamped with when it was taken; once no longer
//! tracked, said once. The authority relays it to the other workers' apps.

use super::*;
use cobuild_robot::people::Person;
use cobuild_ros::authority::relay::REPORT_PERIOD;

pub(super) fn report_worker(time: Res<Time>, mut authority: ResMut<SiteAuthority>, people: Query<&Person>) {
    if authority.client.is_none() {
        return;
    }
    let now = time.elapsed_secs_f64();
    let me = people.iter().find(|p| p.id == authority.worker && !p.source.is_remote());
    match me {
        Some(p) if now - authority.pose_reported >= REPORT_PERIOD.as_secs_f64() => {
            // When it was taken, on the system clock the other apps read.
            let age = std::time::Duration::from_secs_f64((now - p.stamp).max(0.0));
            let seen = cobuild_ros::people::SeenPerson {
                id: p.id.clone(),
                head: p.head,
                hands: p.hands.clone(),
                seen: std::time::SystemTime::now() - age,
            };
            if let Some(c) = authority.client.as_ref() {
                c.report_pose(Some(&seen));
            }
            authority.pose_reported = now;
            authority.worker_tracked = true;
        }
        None if authority.worker_tracked => {
            if let Some(c) = authority.client.as_ref() {
                c.report_pose(None);
            }
            authority.worker_tracked = false;
        }
        _ => {}
    }
}
