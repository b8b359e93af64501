//! Issues as BCF 2.1 (the buildingSMART BIM Collaboration Format): a zip of
//! `bcf.version`, `project.bcfp` and one folder per topic holding its
//! `markup.bcf` (title, description, author, date, a comment with the
//! robot's reason), its `viewpoint.bcfv` (the components by IFC GlobalId, a
//! perspective camera in the model's coordinates) and, where there is one,
//! its `snapshot.png`. Element order and names follow the 2.1 schemas
//! (markup.xsd, visinfo.xsd, version.xsd), which readers validate against.

use std::io::Write as _;

use crate::progress::date_time;

/// A perspective camera in the model's coordinates (metres, Z up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: [f64; 3],
    pub direction: [f64; 3],
    pub up: [f64; 3],
    /// Vertical field of view, degrees.
    pub fov_deg: f64,
}

impl Camera {
    /// A camera 4.5 m back along −Y and 1.5 m up from the middle of
    /// `points`, looking at it: a view of the components where nobody
    /// recorded the one that showed them.
    pub fn looking_at(points: &[[f64; 3]]) -> Camera {
        let n = points.len().max(1) as f64;
        let c = points.iter().fold([0.0; 3], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]);
        let position = [c[0], c[1] - 4.5, c[2] + 1.5];
        let d = [c[0] - position[0], c[1] - position[1], c[2] - position[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
        let direction = [d[0] / len, d[1] / len, d[2] / len];
        // Up: perpendicular to the direction, in the plane with Z.
        let dz = direction[2];
        let up = [-direction[0] * dz, -direction[1] * dz, 1.0 - dz * dz];
        let ul = (up[0] * up[0] + up[1] * up[1] + up[2] * up[2]).sqrt().max(1e-9);
        Camera { position, direction, up: [up[0] / ul, up[1] / ul, up[2] / ul], fov_deg: 60.0 }
    }
}

/// One issue.
#[derive(Clone, Debug, PartialEq)]
pub struct Topic {
    /// A UUID (BCF's GUIDs are UUIDs, not IFC's 22-character ones).
    pub guid: String,
    pub title: String,
    /// What went wrong, in the robot's words.
    pub description: String,
    /// "Issue", "Error", …
    pub topic_type: String,
    pub labels: Vec<String>,
    /// Milliseconds since the Unix epoch.
    pub created_ms: i64,
    /// The elements concerned, by IFC GlobalId.
    pub components: Vec<String>,
    pub camera: Camera,
    /// A PNG of what the camera showed.
    pub snapshot: Option<Vec<u8>>,
}

/// A UUID made from `seed` (version 4's layout, its bits from the seed, so
/// the same issue exported twice keeps its GUID).
pub fn uuid_of(seed: &str) -> String {
    let a = crate::step::fnv1a(0x243f_6a88_85a3_08d3, seed.as_bytes());
    let b = crate::step::fnv1a(0x1319_8a2e_0370_7344, seed.as_bytes());
    let a = (a & 0xffff_ffff_ffff_0fff) | 0x0000_0000_0000_4000;
    let b = (b & 0x3fff_ffff_ffff_ffff) | 0x8000_0000_0000_0000;
    format!(
        "{:08x}-{:04x}-{:04x}-{:04x}-{:012x}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;").replace('\'', "&apos;")
}

fn point(tag: &str, p: [f64; 3]) -> String {
    format!("<{tag}><X>{}</X><Y>{}</Y><Z>{}</Z></{tag}>", p[0], p[1], p[2])
}

const XML_HEAD: &str = r#"<?xml version="1.0" encoding="UTF-8"?>"#;

fn markup(t: &Topic, model_file: &str, ifc_project: Option<&str>, viewpoint: &str) -> String {
    let date = date_time(t.created_ms);
    let project = ifc_project.map(|p| format!(r#" IfcProject="{}""#, xml(p))).unwrap_or_default();
    let labels: String = t.labels.iter().map(|l| format!("<Labels>{}</Labels>", xml(l))).collect();
    let snapshot = if t.snapshot.is_some() { "<Snapshot>snapshot.png</Snapshot>" } else { "" };
    format!(
        r#"{XML_HEAD}
<Markup xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xmlns:xsd="http://www.w3.org/2001/XMLSchema">
  <Header><File{project} isExternal="true"><Filename>{file}</Filename><Date>{date}</Date></File></Header>
  <Topic Guid="{guid}" TopicType="{kind}" TopicStatus="Open">
    <Title>{title}</Title>{labels}
    <CreationDate>{date}</CreationDate>
    <CreationAuthor>Cobuild</CreationAuthor>
    <Description>{description}</Description>
  </Topic>
  <Comment Guid="{comment}">
    <Date>{date}</Date>
    <Author>Cobuild</Author>
    <Comment>{description}</Comment>
    <Viewpoint Guid="{viewpoint}"/>
  </Comment>
  <Viewpoints Guid="{viewpoint}"><Viewpoint>viewpoint.bcfv</Viewpoint>{snapshot}</Viewpoints>
</Markup>
"#,
        file = xml(model_file),
        guid = t.guid,
        kind = xml(&t.topic_type),
        title = xml(&t.title),
        description = xml(&t.description),
        comment = uuid_of(&format!("{}/comment", t.guid)),
    )
}

fn visualization(t: &Topic, viewpoint: &str) -> String {
    // (A Selection, where there is one, holds at least one Component.)
    let selection = if t.components.is_empty() {
        String::new()
    } else {
        let list: String = t.components.iter().map(|g| format!(r#"<Component IfcGuid="{}"/>"#, xml(g))).collect();
        format!("<Selection>{list}</Selection>")
    };
    let c = &t.camera;
    format!(
        r#"{XML_HEAD}
<VisualizationInfo Guid="{viewpoint}" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xmlns:xsd="http://www.w3.org/2001/XMLSchema">
  <Components>
    {selection}
    <Visibility DefaultVisibility="true"/>
  </Components>
  <PerspectiveCamera>
    {}
    {}
    {}
    <FieldOfView>{}</FieldOfView>
  </PerspectiveCamera>
</VisualizationInfo>
"#,
        point("CameraViewPoint", c.position),
        point("CameraDirection", c.direction),
        point("CameraUpVector", c.up),
        c.fov_deg,
    )
}

/// The BCF 2.1 zip of `topics` about `model_file` (its IfcProject's GlobalId
/// where known), for the project `project_name`.
pub fn write_bcf(project_name: &str, model_file: &str, ifc_project: Option<&str>, topics: &[Topic]) -> Vec<u8> {
    let mut zip = Zip::default();
    zip.add(
        "bcf.version",
        format!(
            r#"{XML_HEAD}
<Version VersionId="2.1" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="version.xsd">
  <DetailedVersion>2.1</DetailedVersion>
</Version>
"#
        )
        .as_bytes(),
    );
    zip.add(
        "project.bcfp",
        format!(
            r#"{XML_HEAD}
<ProjectExtension xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xmlns:xsd="http://www.w3.org/2001/XMLSchema">
  <Project ProjectId="{}"><Name>{}</Name></Project>
  <ExtensionSchema></ExtensionSchema>
</ProjectExtension>
"#,
            uuid_of(&format!("project/{project_name}")),
            xml(project_name)
        )
        .as_bytes(),
    );
    for t in topics {
        let viewpoint = uuid_of(&format!("{}/viewpoint", t.guid));
        zip.add(&format!("{}/markup.bcf", t.guid), markup(t, model_file, ifc_project, &viewpoint).as_bytes());
        zip.add(&format!("{}/viewpoint.bcfv", t.guid), visualization(t, &viewpoint).as_bytes());
        if let Some(png) = &t.snapshot {
            zip.add(&format!("{}/snapshot.png", t.guid), png);
        }
    }
    zip.finish()
}

/// A zip archive with every entry stored (BCF readers take any method; the
/// PNGs are compressed already).
#[derive(Default)]
struct Zip {
    out: Vec<u8>,
    central: Vec<u8>,
    count: u16,
}

impl Zip {
    fn add(&mut self, name: &str, data: &[u8]) {
        let crc = crc32fast::hash(data);
        let offset = self.out.len() as u32;
        let size = data.len() as u32;
        // 1980-01-01 00:00 in DOS time: the archive does not depend on the clock.
        let (time, date) = (0u16, 0x21u16);
        let name = name.as_bytes();
        let mut local = Vec::new();
        local.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        for v in [20u16, 0x0800, 0, time, date] {
            local.extend_from_slice(&v.to_le_bytes());
        }
        for v in [crc, size, size] {
            local.extend_from_slice(&v.to_le_bytes());
        }
        local.extend_from_slice(&(name.len() as u16).to_le_bytes());
        local.extend_from_slice(&0u16.to_le_bytes());
        local.extend_from_slice(name);
        let _ = self.out.write_all(&local);
        self.out.extend_from_slice(data);

        let c = &mut self.central;
        c.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        for v in [20u16, 20, 0x0800, 0, time, date] {
            c.extend_from_slice(&v.to_le_bytes());
        }
        for v in [crc, size, size] {
            c.extend_from_slice(&v.to_le_bytes());
        }
        for v in [name.len() as u16, 0, 0, 0, 0] {
            c.extend_from_slice(&v.to_le_bytes());
        }
        c.extend_from_slice(&0u32.to_le_bytes());
        c.extend_from_slice(&offset.to_le_bytes());
        c.extend_from_slice(name);
        self.count += 1;
    }

    fn finish(mut self) -> Vec<u8> {
        let at = self.out.len() as u32;
        let size = self.central.len() as u32;
        self.out.extend_from_slice(&self.central);
        self.out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
        for v in [0u16, 0, self.count, self.count] {
            self.out.extend_from_slice(&v.to_le_bytes());
        }
        self.out.extend_from_slice(&size.to_le_bytes());
        self.out.extend_from_slice(&at.to_le_bytes());
        self.out.extend_from_slice(&0u16.to_le_bytes());
        self.out
    }
}
