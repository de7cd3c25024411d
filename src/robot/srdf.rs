//! SRDF (MoveIt's semantic robot description), read with `roxmltree` and converted
//! here into the crate's own types: groups, named states, end effectors and the
//! disabled collision pairs. Checked against the URDF once, then trusted.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A planning group: chains, joints, links and subgroups, as written.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Group {
    pub name: String,
    /// `<chain base_link tip_link>`.
    pub chains: Vec<(String, String)>,
    /// `<joint name>`.
    pub joints: Vec<String>,
    /// `<link name>`.
    pub links: Vec<String>,
    /// `<group name>` inside the group.
    pub subgroups: Vec<String>,
}

/// A named configuration of a group (`<group_state>`): joint values (rad or m).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GroupState {
    pub name: String,
    pub group: String,
    pub joints: Vec<(String, f64)>,
}

/// An end effector: the group that is the hand, the link it hangs from.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EndEffector {
    pub name: String,
    pub parent_link: String,
    pub group: String,
    pub parent_group: Option<String>,
}

/// A link pair whose contact is never checked (`<disable_collisions>`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DisabledPair {
    pub link1: String,
    pub link2: String,
    /// MoveIt's reason ("Adjacent", "Never", "Default", ...), if given.
    pub reason: Option<String>,
}

/// A parsed SRDF.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Srdf {
    /// The file it was read from.
    pub path: PathBuf,
    /// `<robot name>`.
    pub robot: String,
    pub groups: Vec<Group>,
    pub group_states: Vec<GroupState>,
    pub end_effectors: Vec<EndEffector>,
    pub disabled_collisions: Vec<DisabledPair>,
}

fn err(path: &Path, message: String) -> Error {
    Error::Srdf {
        path: path.to_path_buf(),
        message,
    }
}

/// "line L: <element ...>" for a node, for messages.
fn at(doc: &roxmltree::Document, n: roxmltree::Node) -> String {
    let p = doc.text_pos_at(n.range().start);
    format!("line {}: <{}>", p.row, n.tag_name().name())
}

fn attr<'a>(
    path: &Path,
    doc: &roxmltree::Document,
    n: roxmltree::Node<'a, '_>,
    name: &str,
) -> Result<&'a str> {
    n.attribute(name)
        .ok_or_else(|| err(path, format!("{} has no '{name}' attribute", at(doc, n))))
}

/// A group's chains `(base_link, tip_link)` and joint names, subgroups included.
type Flat<'a> = (Vec<&'a (String, String)>, Vec<&'a str>);

impl Srdf {
    /// Read and parse an SRDF file.
    pub fn load(path: &Path) -> Result<Srdf> {
        let text = std::fs::read_to_string(path).map_err(|cause| Error::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        Self::parse(&text, path)
    }

    /// Parse SRDF text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Srdf> {
        let doc = roxmltree::Document::parse(text)
            .map_err(|e| err(path, format!("not readable XML: {e}")))?;
        let root = doc.root_element();
        if !root.has_tag_name("robot") {
            return Err(err(
                path,
                format!(
                    "the root element is <{}>, not <robot>",
                    root.tag_name().name()
                ),
            ));
        }
        let mut s = Srdf {
            path: path.to_path_buf(),
            robot: root.attribute("name").unwrap_or_default().to_string(),
            groups: Vec::new(),
            group_states: Vec::new(),
            end_effectors: Vec::new(),
            disabled_collisions: Vec::new(),
        };
        for n in root.children().filter(|n| n.is_element()) {
            match n.tag_name().name() {
                "group" => {
                    let mut g = Group {
                        name: attr(path, &doc, n, "name")?.to_string(),
                        chains: Vec::new(),
                        joints: Vec::new(),
                        links: Vec::new(),
                        subgroups: Vec::new(),
                    };
                    for c in n.children().filter(|c| c.is_element()) {
                        match c.tag_name().name() {
                            "chain" => g.chains.push((
                                attr(path, &doc, c, "base_link")?.to_string(),
                                attr(path, &doc, c, "tip_link")?.to_string(),
                            )),
                            "joint" => g.joints.push(attr(path, &doc, c, "name")?.to_string()),
                            "link" => g.links.push(attr(path, &doc, c, "name")?.to_string()),
                            "group" => g.subgroups.push(attr(path, &doc, c, "name")?.to_string()),
                            _ => {}
                        }
                    }
                    s.groups.push(g);
                }
                "group_state" => {
                    let mut st = GroupState {
                        name: attr(path, &doc, n, "name")?.to_string(),
                        group: attr(path, &doc, n, "group")?.to_string(),
                        joints: Vec::new(),
                    };
                    for c in n.children().filter(|c| c.has_tag_name("joint")) {
                        let name = attr(path, &doc, c, "name")?;
                        let value = attr(path, &doc, c, "value")?;
                        // a multi-dof joint lists several numbers; postgrasp's are one
                        let v = value
                            .split_whitespace()
                            .next()
                            .and_then(|t| t.parse::<f64>().ok())
                            .filter(|v| v.is_finite())
                            .ok_or_else(|| {
                                err(
                                    path,
                                    format!(
                                        "{} of joint '{name}' in state '{}': value '{value}' is not a finite number",
                                        at(&doc, c),
                                        st.name
                                    ),
                                )
                            })?;
                        st.joints.push((name.to_string(), v));
                    }
                    s.group_states.push(st);
                }
                "end_effector" => s.end_effectors.push(EndEffector {
                    name: attr(path, &doc, n, "name")?.to_string(),
                    parent_link: attr(path, &doc, n, "parent_link")?.to_string(),
                    group: attr(path, &doc, n, "group")?.to_string(),
                    parent_group: n.attribute("parent_group").map(str::to_string),
                }),
                "disable_collisions" => s.disabled_collisions.push(DisabledPair {
                    link1: attr(path, &doc, n, "link1")?.to_string(),
                    link2: attr(path, &doc, n, "link2")?.to_string(),
                    reason: n.attribute("reason").map(str::to_string),
                }),
                _ => {}
            }
        }
        Ok(s)
    }

    /// The group of that name, or an error listing the groups there are.
    pub fn group(&self, name: &str) -> Result<&Group> {
        self.groups.iter().find(|g| g.name == name).ok_or_else(|| {
            let names: Vec<&str> = self.groups.iter().map(|g| g.name.as_str()).collect();
            err(
                &self.path,
                format!(
                    "no group named '{name}' (the groups are: {})",
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                ),
            )
        })
    }

    /// Every element checked against the URDF: links and joints named exist, groups
    /// named by states, end effectors and subgroups exist. Errors name the element.
    pub fn validate(&self, robot: &urdf_rs::Robot) -> Result<()> {
        let links: HashSet<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        let joints: HashSet<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
        let link = |l: &str, what: String| -> Result<()> {
            if links.contains(l) {
                Ok(())
            } else {
                Err(err(
                    &self.path,
                    format!("{what} names link '{l}', which the URDF does not have"),
                ))
            }
        };
        let joint = |j: &str, what: String| -> Result<()> {
            if joints.contains(j) {
                Ok(())
            } else {
                Err(err(
                    &self.path,
                    format!("{what} names joint '{j}', which the URDF does not have"),
                ))
            }
        };
        for g in &self.groups {
            for (b, t) in &g.chains {
                link(b, format!("group '{}' <chain base_link>", g.name))?;
                link(t, format!("group '{}' <chain tip_link>", g.name))?;
            }
            for j in &g.joints {
                joint(j, format!("group '{}' <joint>", g.name))?;
            }
            for l in &g.links {
                link(l, format!("group '{}' <link>", g.name))?;
            }
            for sg in &g.subgroups {
                self.group(sg)?;
            }
        }
        for st in &self.group_states {
            self.group(&st.group)?;
            for (j, _) in &st.joints {
                joint(j, format!("group_state '{}'", st.name))?;
            }
        }
        for e in &self.end_effectors {
            link(
                &e.parent_link,
                format!("end_effector '{}' parent_link", e.name),
            )?;
            self.group(&e.group)?;
            if let Some(pg) = &e.parent_group {
                self.group(pg)?;
            }
        }
        for d in &self.disabled_collisions {
            link(
                &d.link1,
                format!("disable_collisions ('{}', '{}') link1", d.link1, d.link2),
            )?;
            link(
                &d.link2,
                format!("disable_collisions ('{}', '{}') link2", d.link1, d.link2),
            )?;
        }
        Ok(())
    }

    /// A group's chains and joints, its subgroups' included (each group once).
    fn flatten<'a>(&'a self, name: &str, seen: &mut Vec<&'a str>) -> Result<Flat<'a>> {
        let g = self.group(name)?;
        if seen.contains(&g.name.as_str()) {
            return Ok((Vec::new(), Vec::new()));
        }
        seen.push(&g.name);
        let mut chains: Vec<&(String, String)> = g.chains.iter().collect();
        let mut joints: Vec<&str> = g.joints.iter().map(String::as_str).collect();
        for sg in &g.subgroups {
            let (c, j) = self.flatten(sg, seen)?;
            chains.extend(c);
            joints.extend(j);
        }
        Ok((chains, joints))
    }

    /// `(base, tip)` of a group that is one serial chain: its `<chain>`, or the path
    /// its moving joints span in the URDF. The tip is the end effector's parent link
    /// when an end effector hangs from the group below that path's end.
    pub fn chain_of(&self, name: &str, robot: &urdf_rs::Robot) -> Result<(String, String)> {
        let (chains, joints) = self.flatten(name, &mut Vec::new())?;
        let (base, tip) = match chains.as_slice() {
            [c] => (c.0.clone(), c.1.clone()),
            [] => {
                let by_name: HashMap<&str, &urdf_rs::Joint> =
                    robot.joints.iter().map(|j| (j.name.as_str(), j)).collect();
                let js: Vec<&urdf_rs::Joint> = joints
                    .iter()
                    .filter_map(|j| by_name.get(j).copied())
                    .collect();
                let parents: HashSet<&str> = js.iter().map(|j| j.parent.link.as_str()).collect();
                let children: HashSet<&str> = js.iter().map(|j| j.child.link.as_str()).collect();
                let bases: Vec<&str> = parents.difference(&children).copied().collect();
                let tips: Vec<&str> = children.difference(&parents).copied().collect();
                match (bases.as_slice(), tips.as_slice()) {
                    ([b], [t]) => (b.to_string(), t.to_string()),
                    _ => {
                        return Err(err(
                            &self.path,
                            format!(
                                "group '{name}' is not one serial chain (its joints start at {:?} and end at {:?}): give [robot] base and tip",
                                bases, tips
                            ),
                        ));
                    }
                }
            }
            _ => {
                return Err(err(
                    &self.path,
                    format!(
                        "group '{name}' has {} chains: give [robot] base and tip",
                        chains.len()
                    ),
                ));
            }
        };
        // an end effector of this group, fixed below the chain's end, is the tip
        let ee = self.end_effectors.iter().find(|e| {
            e.parent_group.as_deref() == Some(name) || (e.parent_group.is_none() && e.group == name)
        });
        let tip = match ee {
            Some(e) if e.parent_link != tip && descends(robot, &e.parent_link, &tip) => {
                e.parent_link.clone()
            }
            _ => tip,
        };
        Ok((base, tip))
    }

    /// The joint values of a named state for `joint_names` (a chain's, in order).
    /// Every one must be in the state.
    pub fn state(&self, name: &str, joint_names: &[&str]) -> Result<Vec<f64>> {
        let st = self
            .group_states
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = self.group_states.iter().map(|s| s.name.as_str()).collect();
                err(
                    &self.path,
                    format!(
                        "no group_state named '{name}' (the states are: {})",
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                )
            })?;
        joint_names
            .iter()
            .map(|j| {
                st.joints
                    .iter()
                    .find(|(n, _)| n == j)
                    .map(|(_, v)| *v)
                    .ok_or_else(|| {
                        err(
                            &self.path,
                            format!(
                                "group_state '{name}' (group '{}') gives no value for joint '{j}'",
                                st.group
                            ),
                        )
                    })
            })
            .collect()
    }

    /// The links of end effector `e`'s group: those it names and its joints' children.
    fn end_effector_group<'a>(
        &'a self,
        e: &EndEffector,
        child_of: &HashMap<&str, &'a str>,
    ) -> Option<HashSet<&'a str>> {
        let g = self.group(&e.group).ok()?;
        let mut links: HashSet<&str> = g.links.iter().map(String::as_str).collect();
        links.extend(
            g.joints
                .iter()
                .filter_map(|j| child_of.get(j.as_str()).copied()),
        );
        Some(links)
    }

    /// Every link of every end effector's group (URDF names, sorted): the links that
    /// hold what the robot carries.
    pub fn end_effector_links(&self, robot: &urdf_rs::Robot) -> Vec<String> {
        let child_of = child_links(robot);
        let mut out: Vec<String> = self
            .end_effectors
            .iter()
            .filter_map(|e| self.end_effector_group(e, &child_of))
            .flatten()
            .map(str::to_string)
            .collect();
        out.sort();
        out.dedup();
        out
    }

    /// The hand link of the first end effector that has one: the root of its group's
    /// links (those named and the joints' children), at or below its parent link.
    pub fn end_effector_hand(&self, robot: &urdf_rs::Robot) -> Option<String> {
        let parent_of: HashMap<&str, &str> = robot
            .joints
            .iter()
            .map(|j| (j.child.link.as_str(), j.parent.link.as_str()))
            .collect();
        let child_of = child_links(robot);
        self.end_effectors.iter().find_map(|e| {
            let links = self.end_effector_group(e, &child_of)?;
            let roots: Vec<&str> = links
                .iter()
                .copied()
                .filter(|l| parent_of.get(l).is_none_or(|p| !links.contains(p)))
                .collect();
            match roots.as_slice() {
                [one] if descends(robot, one, &e.parent_link) => Some(one.to_string()),
                _ => None,
            }
        })
    }
}

/// Each joint's child link, by joint name.
fn child_links(robot: &urdf_rs::Robot) -> HashMap<&str, &str> {
    robot
        .joints
        .iter()
        .map(|j| (j.name.as_str(), j.child.link.as_str()))
        .collect()
}

/// True when `link` is `ancestor` or below it in the URDF tree.
fn descends(robot: &urdf_rs::Robot, link: &str, ancestor: &str) -> bool {
    let parent_of: HashMap<&str, &str> = robot
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), j.parent.link.as_str()))
        .collect();
    let mut cur = link;
    for _ in 0..=robot.joints.len() {
        if cur == ancestor {
            return true;
        }
        match parent_of.get(cur) {
            Some(p) => cur = p,
            None => return false,
        }
    }
    false
}

/// Where an SRDF for the URDF at `urdf` is looked for when a scene names none: beside
/// it (`NAME.srdf`, `ROBOT.srdf`), then in its package's `srdf/` and `config/`
/// folders. `robot` is the URDF's `<robot name>`.
pub fn srdf_candidates(urdf: &Path, robot: &str) -> Vec<PathBuf> {
    let dir = urdf.parent().unwrap_or(Path::new("."));
    let stem = urdf
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut names = vec![format!("{stem}.srdf")];
    if !robot.is_empty() && robot != stem {
        names.push(format!("{robot}.srdf"));
    }
    let mut folders = vec![dir.to_path_buf()];
    if let Some(package) = dir.parent() {
        folders.push(package.join("srdf"));
        folders.push(package.join("config"));
    }
    let mut out = Vec::new();
    for folder in folders {
        for n in &names {
            out.push(folder.join(n));
        }
    }
    out
}
