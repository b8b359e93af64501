//! The people monitors' changes to the session's journal: each
//! [`SafetyChanged`] of a robot as a [`SafetyLine`], in words — the state,
//! the person and where their pose came from, d, S_p and its terms, the
//! speed, and who resumed.

use bevy::prelude::*;
use cobuild_robot::people::{Person, PersonSource, SafetyChanged};
use cobuild_session::SafetyLine;

/// A source as the journal names it.
fn source_name(source: PersonSource) -> &'static str {
    match source {
        PersonSource::Headset => "headset",
        PersonSource::Sensors => "site sensors",
        PersonSource::Authority => "site authority",
        PersonSource::Scripted => "script",
    }
}

pub(crate) fn journal_safety(
    mut changes: MessageReader<SafetyChanged>,
    people: Query<&Person>,
    mut lines: MessageWriter<SafetyLine>,
) {
    for c in changes.read() {
        let t = &c.transition;
        let mut detail = Vec::new();
        if let Some((d, sp)) = t.figures {
            if let Some(p) = t.state.person().and_then(|id| people.iter().find(|p| p.id == id)) {
                detail.push(format!("person {} ({})", p.id, source_name(p.source)));
            }
            detail.push(format!(
                "d {d:.3} m, S_p {:.3} m = v_h {:.2} m/s × (T_r {:.3} s + T_s {:.3} s) + v_r {:.3} m/s × T_r + B {:.3} m + C {:.2} m + Z_d {:.2} m + Z_r {:.2} m",
                sp.distance(),
                sp.v_h,
                sp.t_r,
                sp.t_s,
                sp.v_r,
                sp.b,
                sp.c,
                sp.z_d,
                sp.z_r
            ));
        }
        detail.push(format!("speed {:.0} %", t.scale * 100.0));
        if t.resumed {
            detail.push("resumed by the worker".into());
        }
        lines.write(SafetyLine {
            at_ms: cobuild_task::now_ms(),
            robot: c.robot,
            state: t.state.line(),
            detail: detail.join("; "),
        });
    }
}
