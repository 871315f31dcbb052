//! Bodies put together: a `<mount>` element in a body's URDF puts another URDF (an arm, say) on
//! one of the body's links, so that an arm that comes without a head and cameras can be used
//! with another body's:
//!
//! ```xml
//! <mount urdf="franka_panda/panda.urdf" parent="torso" name="arm_mount_joint">
//!   <origin xyz="-0.46 0.22 -0.03" rpy="0 0 0"/>
//! </mount>
//! ```
//!
//! `urdf` is the mounted file, relative to the body's URDF (or `package://`, `file://`, as mesh
//! paths); `parent` is the body's link it is fixed to; the optional `name` is the fixed joint's
//! (default `mount_<root link>`); `origin` is the mounted root link's pose in `parent`'s frame.
//!
//! [`resolve_mounts`] replaces each `<mount>` by the mounted file's links, joints and materials
//! and that fixed joint, and rewrites the mounted file's mesh paths relative to the body's folder.
//! The result is one ordinary URDF: what a run directory keeps, and what reads back the same.

use std::path::{Component, Path, PathBuf};

use crate::error::SimError;

/// The element's name.
pub const MOUNT: &str = "mount";

/// Whether `text` (a URDF) still holds a `<mount>` element: one that only a URDF read from its
/// file can resolve (the mounted file is found beside it).
pub fn has_mount(text: &str) -> bool {
    text.contains("<mount") && mount_elements(text).is_ok_and(|m| !m.is_empty())
}

fn mount_elements(text: &str) -> Result<Vec<std::ops::Range<usize>>, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| e.to_string())?;
    Ok(doc
        .root_element()
        .children()
        .filter(|n| n.is_element() && n.tag_name().name() == MOUNT)
        .map(|n| n.range())
        .collect())
}

/// The URDF `text` (the file `label`, in the folder `dir`) with every `<mount>` replaced by what
/// it mounts. A URDF without mounts comes back unchanged. A mounted file may not mount others.
pub fn resolve_mounts(text: &str, label: &str, dir: &Path) -> Result<String, SimError> {
    if !text.contains("<mount") {
        return Ok(text.to_string());
    }
    let parse_err = |file: &str, e: roxmltree::Error| SimError::UrdfParse {
        file: file.to_string(),
        message: e.to_string(),
    };
    let doc = roxmltree::Document::parse(text).map_err(|e| parse_err(label, e))?;
    let body = doc.root_element();
    let body_links: Vec<&str> = elements(body, "link").filter_map(|l| l.attribute("name")).collect();
    let body_joints: Vec<&str> = elements(body, "joint").filter_map(|j| j.attribute("name")).collect();
    let mut out = String::with_capacity(text.len());
    let mut at = 0;
    for (k, m) in elements(body, MOUNT).enumerate() {
        let item = format!("<mount> #{k}");
        let invalid = |message: String| SimError::UrdfInvalid {
            file: label.to_string(),
            item: item.clone(),
            message,
        };
        let attr = |name: &str| {
            m.attribute(name).ok_or_else(|| {
                invalid(format!(
                    "has no `{name}` attribute (<mount urdf=\"ARM.urdf\" parent=\"LINK\">)"
                ))
            })
        };
        let (file, parent) = (attr("urdf")?, attr("parent")?);
        if !body_links.contains(&parent) {
            return Err(invalid(format!("parent link `{parent}` is not a link of this URDF")));
        }
        let path = crate::mesh::resolve(file, dir).map_err(|e| invalid(format!("the mounted URDF {e}")))?;
        let arm_text = std::fs::read_to_string(&path).map_err(|e| SimError::io(&path, e))?;
        let arm_label = path.display().to_string();
        let arm_doc = roxmltree::Document::parse(&arm_text).map_err(|e| parse_err(&arm_label, e))?;
        let arm = arm_doc.root_element();
        if arm.tag_name().name() != "robot" {
            return Err(invalid(format!(
                "{arm_label} is not a URDF (its root element is not <robot>)"
            )));
        }
        if elements(arm, MOUNT).next().is_some() {
            return Err(invalid(format!(
                "{arm_label} mounts another file itself; mount every part from the body's URDF"
            )));
        }
        let arm_links: Vec<&str> = elements(arm, "link").filter_map(|l| l.attribute("name")).collect();
        let children: Vec<&str> = elements(arm, "joint")
            .filter_map(|j| j.children().find(|c| c.has_tag_name("child")))
            .filter_map(|c| c.attribute("link"))
            .collect();
        let roots: Vec<&str> = arm_links.iter().copied().filter(|l| !children.contains(l)).collect();
        let [root] = roots[..] else {
            return Err(invalid(format!(
                "{arm_label} must have exactly one root link to mount, found {roots:?}"
            )));
        };
        if let Some(l) = arm_links.iter().find(|l| body_links.contains(l)) {
            return Err(invalid(format!(
                "{arm_label} has a link `{l}`, as the body does: names must differ"
            )));
        }
        if let Some(j) = elements(arm, "joint")
            .filter_map(|j| j.attribute("name"))
            .find(|j| body_joints.contains(j))
        {
            return Err(invalid(format!(
                "{arm_label} has a joint `{j}`, as the body does: names must differ"
            )));
        }
        let default_name = format!("mount_{root}");
        let joint_name = m.attribute("name").unwrap_or(&default_name);
        if body_joints.contains(&joint_name) || elements(arm, "joint").any(|j| j.attribute("name") == Some(joint_name))
        {
            return Err(invalid(format!(
                "the mount joint's name `{joint_name}` is taken: name it with name=\"...\""
            )));
        }
        let origin = m.children().find(|c| c.has_tag_name("origin"));
        let (xyz, rpy) = (
            origin.and_then(|o| o.attribute("xyz")).unwrap_or("0 0 0"),
            origin.and_then(|o| o.attribute("rpy")).unwrap_or("0 0 0"),
        );
        for (what, v) in [("xyz", xyz), ("rpy", rpy)] {
            let ok = v
                .split_whitespace()
                .filter(|s| s.parse::<f64>().is_ok_and(f64::is_finite))
                .count()
                == 3
                && v.split_whitespace().count() == 3;
            if !ok {
                return Err(invalid(format!("origin {what}=\"{v}\" is not three finite numbers")));
            }
        }
        let arm_dir = path.parent().unwrap_or(Path::new("."));
        let mut spliced = format!("<!-- mounted: {file}, its root link `{root}` fixed to `{parent}` -->\n");
        for n in arm.children().filter(|n| n.is_element()) {
            if !matches!(n.tag_name().name(), "link" | "joint" | "material") {
                continue;
            }
            spliced += &with_mesh_paths(&arm_text, n, arm_dir, dir).map_err(invalid)?;
            spliced.push('\n');
        }
        spliced += &format!(
            "<joint name=\"{joint_name}\" type=\"fixed\"><parent link=\"{parent}\"/><child link=\"{root}\"/>\
             <origin xyz=\"{xyz}\" rpy=\"{rpy}\"/></joint>"
        );
        let range = m.range();
        out.push_str(&text[at..range.start]);
        out.push_str(&spliced);
        at = range.end;
    }
    out.push_str(&text[at..]);
    Ok(out)
}

fn elements<'a, 'i>(parent: roxmltree::Node<'a, 'i>, name: &'a str) -> impl Iterator<Item = roxmltree::Node<'a, 'i>> {
    parent
        .children()
        .filter(move |n| n.is_element() && n.tag_name().name() == name)
}

/// The text of `node` (an element of the mounted file `text`), each `<mesh filename>` rewritten
/// to where it resolves from the mounted file's folder `from`, as a path relative to the body's
/// folder `to` (or `file://` and the absolute path when it lies outside `to`).
fn with_mesh_paths(text: &str, node: roxmltree::Node, from: &Path, to: &Path) -> Result<String, String> {
    let range = node.range();
    let mut edits = Vec::new();
    for mesh in node.descendants().filter(|d| d.has_tag_name("mesh")) {
        let Some(attr) = mesh.attributes().find(|a| a.name() == "filename") else {
            continue;
        };
        let path = crate::mesh::resolve(attr.value(), from).map_err(|e| format!("mesh {e}"))?;
        edits.push((attr.range_value(), relative_to(&path, to)));
    }
    let mut out = String::new();
    let mut at = range.start;
    for (r, new) in edits {
        out.push_str(&text[at..r.start]);
        out.push_str(&xml_escape(&new));
        at = r.end;
    }
    out.push_str(&text[at..range.end]);
    Ok(out)
}

/// `path` relative to the folder `dir` when it lies inside it, else `file://` and its absolute
/// path.
fn relative_to(path: &Path, dir: &Path) -> String {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (p, d) = (normalise(&abs(path)), normalise(&abs(dir)));
    match p.strip_prefix(&d) {
        Ok(rel) if !rel.as_os_str().is_empty() => rel
            .components()
            .map(|c| c.as_os_str().to_string_lossy())
            .collect::<Vec<_>>()
            .join("/"),
        _ => format!("file://{}", p.display()),
    }
}

/// `p` without `.` and with each `..` applied (no file-system access).
fn normalise(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    out
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;")
}
