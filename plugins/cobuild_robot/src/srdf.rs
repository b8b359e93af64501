//! SRDF, MoveIt's semantic description beside a URDF: the joint groups, the
//! named postures (`group_state`), and the link pairs that need no collision
//! check (`disable_collisions`). Read plain or from xacro; the model uses the
//! disabled pairs for self-collision and a posture named `ready` or `home`
//! as the robot's home.

use std::path::{Path, PathBuf};

/// What an SRDF file says, as far as Cobuild uses it.
#[derive(Clone, Debug, Default)]
pub struct Srdf {
    /// The file it came from.
    pub source: PathBuf,
    pub groups: Vec<Group>,
    pub states: Vec<GroupState>,
    /// Link pairs never checked against each other, with the reason given.
    pub disabled: Vec<(String, String, String)>,
}

#[derive(Clone, Debug, Default)]
pub struct Group {
    pub name: String,
    /// `<chain base_link tip_link>` where the group is a chain.
    pub chain: Option<(String, String)>,
    pub joints: Vec<String>,
    pub links: Vec<String>,
}

/// A named posture of a group: joint values.
#[derive(Clone, Debug, Default)]
pub struct GroupState {
    pub group: String,
    pub name: String,
    pub joints: Vec<(String, f64)>,
}

impl Srdf {
    /// Reads SRDF text (already expanded, for a xacro file).
    pub fn parse(text: &str, source: &Path) -> Result<Srdf, String> {
        use quick_xml::events::Event;
        let mut reader = quick_xml::Reader::from_str(text);
        let mut srdf = Srdf { source: source.to_path_buf(), ..Default::default() };
        let mut in_group: Option<Group> = None;
        let mut in_state: Option<GroupState> = None;
        let mut saw_robot = false;
        loop {
            let ev = reader.read_event().map_err(|e| format!("not well-formed XML: {e}"))?;
            let (start, empty) = match &ev {
                Event::Start(s) => (Some(s.clone()), false),
                Event::Empty(s) => (Some(s.clone()), true),
                _ => (None, false),
            };
            if let Some(s) = start {
                let name = String::from_utf8_lossy(s.name().as_ref()).into_owned();
                let attr = |key: &str| -> Option<String> {
                    s.attributes()
                        .flatten()
                        .find(|a| a.key.as_ref() == key.as_bytes())
                        .and_then(|a| a.unescape_value().ok().map(|v| v.into_owned()))
                };
                let need = |key: &str| attr(key).ok_or_else(|| format!("<{name}> has no {key}"));
                match name.as_str() {
                    "robot" => saw_robot = true,
                    "group" if in_group.is_none() && in_state.is_none() => {
                        let g = Group { name: need("name")?, ..Default::default() };
                        if empty {
                            srdf.groups.push(g);
                        } else {
                            in_group = Some(g);
                        }
                    }
                    "chain" => {
                        if let Some(g) = in_group.as_mut() {
                            g.chain = Some((need("base_link")?, need("tip_link")?));
                        }
                    }
                    "joint" => {
                        if let Some(st) = in_state.as_mut() {
                            let j = need("name")?;
                            let v = need("value")?;
                            let v: f64 = v
                                .split_whitespace()
                                .next()
                                .and_then(|x| x.parse().ok())
                                .ok_or_else(|| format!("group_state {}: joint {j}: value {v:?} is no number", st.name))?;
                            st.joints.push((j, v));
                        } else if let Some(g) = in_group.as_mut() {
                            g.joints.push(need("name")?);
                        }
                    }
                    "link" => {
                        if let Some(g) = in_group.as_mut() {
                            g.links.push(need("name")?);
                        }
                    }
                    "group_state" => {
                        let st = GroupState { group: need("group")?, name: need("name")?, joints: Vec::new() };
                        if empty {
                            srdf.states.push(st);
                        } else {
                            in_state = Some(st);
                        }
                    }
                    "disable_collisions" => {
                        srdf.disabled.push((need("link1")?, need("link2")?, attr("reason").unwrap_or_default()));
                    }
                    _ => {}
                }
            }
            match ev {
                Event::End(e) => match e.name().as_ref() {
                    b"group" => srdf.groups.extend(in_group.take()),
                    b"group_state" => srdf.states.extend(in_state.take()),
                    _ => {}
                },
                Event::Eof => break,
                _ => {}
            }
        }
        if !saw_robot {
            return Err("no <robot> element: not an SRDF".into());
        }
        Ok(srdf)
    }

    /// Whether the pair `a`–`b` is disabled (either order).
    pub fn is_disabled(&self, a: &str, b: &str) -> bool {
        self.disabled.iter().any(|(x, y, _)| (x == a && y == b) || (x == b && y == a))
    }

    /// The robot's home posture: a state named `ready` or `home` (joint
    /// name → value).
    pub fn home(&self) -> Option<&GroupState> {
        ["ready", "home"].iter().find_map(|n| self.states.iter().find(|s| s.name == *n))
    }
}

/// The SRDF that belongs to the description `urdf`: beside it, named as it
/// is with `.srdf` or `.srdf.xacro` (`fr3.urdf.xacro` → `fr3.srdf.xacro`).
pub fn beside(urdf: &Path) -> Option<PathBuf> {
    let name = urdf.file_name()?.to_str()?;
    let stem = name
        .strip_suffix(".urdf.xacro")
        .or_else(|| name.strip_suffix(".xacro"))
        .or_else(|| name.strip_suffix(".urdf"))
        .unwrap_or(name);
    let dir = urdf.parent()?;
    [format!("{stem}.srdf.xacro"), format!("{stem}.srdf")]
        .into_iter()
        .map(|n| dir.join(n))
        .find(|p| p.is_file())
}
