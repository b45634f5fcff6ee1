//! The recording's blueprint, written directly as blueprint entities (containers, views and
//! their properties): rerun's builder API of 0.36 sets no view properties (legend, axis
//! ranges, camera) and gives its views random ids, so two identical runs would differ. Here
//! every id is derived from the recording id and a counter, and each view can carry the
//! property archetypes the viewer reads (`view/<id>/PlotLegend`, `…/ScalarAxis`,
//! `…/EyeControls3D`, …), as the Python SDK's blueprint does.

use rerun::blueprint::components::{ContainerKind, QueryExpression, RootContainer, ViewClass};
use rerun::external::re_log_types::{BlueprintActivationCommand, LogMsg};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, TimePanelBlueprint, ViewBlueprint, ViewContents, ViewportBlueprint,
};
use rerun::{AsComponents, RecordingStream, RecordingStreamBuilder};

/// A child of a container: a container or a view, by its blueprint path.
#[derive(Clone, Debug)]
pub struct Item {
    path: String,
    /// The container's or view's id.
    id: rerun::external::uuid::Uuid,
}

/// Writes blueprint entities into an in-memory blueprint stream.
pub struct BlueprintWriter {
    rec: RecordingStream,
    storage: rerun::sink::MemorySinkStorage,
    seed: u128,
    count: u128,
}

type Props<'a> = Vec<(&'a str, &'a dyn AsComponents)>;

impl BlueprintWriter {
    /// A blueprint for the application `app_id`; ids are derived from `seed` (a hash of the
    /// recording id), so the same recording gets the same blueprint.
    pub fn new(app_id: &'static str, seed: u128) -> rerun::RecordingStreamResult<Self> {
        let (rec, storage) = RecordingStreamBuilder::new(app_id)
            .recording_id(format!("{:032x}", seed ^ 0xb1e9_7e17))
            .blueprint()
            .memory()?;
        rec.set_log_time_enabled(false);
        // Required for the viewer to identify blueprint data.
        rec.set_time_sequence("blueprint", 0);
        Ok(Self {
            rec,
            storage,
            seed,
            count: 0,
        })
    }

    fn next_id(&mut self) -> rerun::external::uuid::Uuid {
        self.count += 1;
        rerun::external::uuid::Uuid::from_u128(
            self.seed.wrapping_mul(6_364_136_223_846_793_005) ^ self.count,
        )
    }

    /// A view of `class` (`3D`, `2D`, `TimeSeries`, `TextDocument`, `TextLog`, …) named
    /// `name`, showing `origin` and `contents` (query expressions), with property archetypes
    /// logged under `view/<id>/<name>`.
    pub fn view(
        &mut self,
        class: &str,
        name: &str,
        origin: &str,
        contents: &[&str],
        properties: Props,
    ) -> rerun::RecordingStreamResult<Item> {
        let id = self.next_id();
        let path = format!("view/{id}");
        self.rec.log(
            format!("{path}/ViewContents"),
            &ViewContents::new(
                contents
                    .iter()
                    .map(|q| QueryExpression(q.to_string().into())),
            ),
        )?;
        let arch = ViewBlueprint::new(ViewClass(class.to_string().into()))
            .with_display_name(name.to_string())
            .with_space_origin(origin.to_string());
        self.rec.log(path.as_str(), &arch)?;
        for (prop, a) in properties {
            self.rec.log(format!("{path}/{prop}"), a)?;
        }
        Ok(Item { path, id })
    }

    /// A container of `kind` named `name` holding `children`; for tabs, `active` is the
    /// index of the tab shown first.
    pub fn container(
        &mut self,
        kind: ContainerKind,
        name: &str,
        children: &[Item],
        shares: Option<&[f32]>,
        active: Option<usize>,
    ) -> rerun::RecordingStreamResult<Item> {
        let id = self.next_id();
        let path = format!("container/{id}");
        let mut arch = ContainerBlueprint::new(kind)
            .with_display_name(name.to_string())
            .with_contents(children.iter().map(|c| c.path.clone()));
        if let Some(s) = shares {
            arch = match kind {
                ContainerKind::Horizontal => arch.with_col_shares(s.iter().copied()),
                _ => arch.with_row_shares(s.iter().copied()),
            };
        }
        if let Some(a) = active.and_then(|a| children.get(a)) {
            arch = arch.with_active_tab(a.path.clone());
        }
        self.rec.log(path.as_str(), &arch)?;
        Ok(Item { path, id })
    }

    /// Finishes: the viewport with `root`, the time panel on `timeline`; returns the
    /// messages and the activation command to send with them.
    pub fn finish(
        self,
        root: &Item,
        timeline: &str,
    ) -> rerun::RecordingStreamResult<(Vec<LogMsg>, BlueprintActivationCommand)> {
        let viewport = ViewportBlueprint::new()
            .with_root_container(RootContainer(root.id.into()))
            .with_auto_layout(false)
            .with_auto_views(false);
        self.rec.log("viewport", &viewport)?;
        self.rec.log(
            "time_panel",
            &TimePanelBlueprint::new().with_timeline(timeline.to_string()),
        )?;
        let msgs = self.storage.take();
        let blueprint_id = msgs
            .iter()
            .find_map(|m| match m {
                LogMsg::SetStoreInfo(info) => Some(info.info.store_id.clone()),
                _ => None,
            })
            .ok_or_else(|| {
                rerun::RecordingStreamError::Chunk(rerun::log::ChunkError::Malformed {
                    reason: "the blueprint stream wrote no store info".into(),
                })
            })?;
        Ok((
            msgs,
            BlueprintActivationCommand {
                blueprint_id,
                make_active: true,
                make_default: true,
            },
        ))
    }
}

/// The blueprint of a run: the 3D view beside tabs of plots (struts, payload, disturbance,
/// base wrench, spectra, |T|, phase, Bode, run info), each tab named, each plot titled with
/// its unit, its legend small in a corner and its range the steady one (after the settle
/// time); the eye frames the whole isolator.
pub(crate) fn layout(
    meta: &mvis_record::RunMeta,
    r: &crate::RerunRecorder,
) -> rerun::RecordingStreamResult<(Vec<LogMsg>, BlueprintActivationCommand)> {
    use rerun::blueprint::components::{Corner2D, Eye3DKind, LockRangeDuringZoom};
    use rerun::external::re_sdk_types::blueprint::archetypes::{
        EyeControls3D, PlotLegend, ScalarAxis,
    };

    let mut w = BlueprintWriter::new("mvis", mvis_record::stable_hash128(&meta.recording_id))?;
    // Six series in a plot a tenth of the window tall: a legend would hide a third of it
    // (and strut 5). The colours are keyed once per tab instead (hovering shows the names).
    let legend = PlotLegend::new()
        .with_corner(Corner2D::RightTop)
        .with_visible(false);
    let mut tabs = Vec::new();
    // Time-series tabs, by message group.
    let groups: [(&str, &[&str]); 5] = [
        ("struts", &["plots/struts"]),
        ("payload", &["plots/payload"]),
        ("disturbance", &["plots/disturbance"]),
        ("base wrench", &["plots/base_wrench"]),
        ("sensors", &["plots/sensor"]),
    ];
    for (name, prefixes) in groups {
        let mut views = Vec::new();
        for p in r
            .plots
            .iter()
            .filter(|p| prefixes.iter().any(|x| p.entity.starts_with(x)))
        {
            let range = p.range();
            let axis = ScalarAxis::new()
                .with_range(rerun::components::Range1D::new(range[0], range[1]))
                .with_zoom_lock(LockRangeDuringZoom(false.into()));
            let origin = format!("/{}", p.entity);
            let contents = format!("+ {origin}/**");
            views.push(w.view(
                "TimeSeries",
                &p.title,
                &origin,
                &[&contents],
                vec![("PlotLegend", &legend), ("ScalarAxis", &axis)],
            )?);
        }
        if !views.is_empty() {
            let key = w.view(
                "TextDocument",
                "colour key",
                "/info/key",
                &["+ /info/key"],
                Vec::new(),
            )?;
            let mut children = vec![key];
            let n = views.len();
            children.extend(views);
            let mut shares = vec![0.6f32];
            shares.extend(std::iter::repeat_n(1.0f32, n));
            tabs.push(w.container(
                ContainerKind::Vertical,
                name,
                &children,
                Some(&shares),
                None,
            )?);
        }
    }
    // Spectra.
    if !r.spectra_groups.is_empty() {
        let mut views = Vec::new();
        for (g, rigid) in &r.spectra_groups {
            let key = g.split(' ').next().unwrap_or(g);
            let origin = format!("/spectra/{key}");
            let contents = format!("+ {origin}/**");
            views.push(w.view(
                "2D",
                &if *rigid {
                    format!("spectrum of the {g}: rigid mount and isolated, expected lines marked")
                } else {
                    format!("spectrum of the {g}: isolated, expected lines marked")
                },
                &origin,
                &[&contents],
                Vec::new(),
            )?);
        }
        tabs.push(w.container(ContainerKind::Vertical, "spectra", &views, None, None)?);
    }
    // Transmissibility: |T| and phase views per method, the diagonal pairs.
    if !r.has_transmissibility.is_empty() {
        for (what, title) in [("magnitude_db", "|T| [dB]"), ("phase_deg", "phase [deg]")] {
            let mut views = Vec::new();
            for m in &r.has_transmissibility {
                let origin = format!("/transmissibility/{m}/{what}");
                let mut contents =
                    vec![format!("+ {origin}/grid/**"), format!("+ {origin}/legend")];
                contents.extend(r.diag_pairs.iter().map(|p| format!("+ {origin}/{p}/**")));
                contents.extend(r.diag_pairs.iter().map(|p| format!("+ {origin}/{p}")));
                let c: Vec<&str> = contents.iter().map(String::as_str).collect();
                views.push(w.view(
                    "2D",
                    &format!("{m}: {title} of the diagonal pairs vs frequency (log)"),
                    &origin,
                    &c,
                    Vec::new(),
                )?);
            }
            let name = if what == "magnitude_db" {
                "transmissibility |T|"
            } else {
                "transmissibility phase"
            };
            tabs.push(w.container(ContainerKind::Vertical, name, &views, None, None)?);
        }
    }
    if !r.waterfalls.is_empty() {
        let mut views = Vec::new();
        for c in &r.waterfalls {
            let origin = format!("/waterfall/{c}");
            views.push(w.view(
                "2D",
                &format!(
                    "waterfall of {c}: speed against frequency, log amplitude (waterfall_{c}.png)"
                ),
                &origin,
                &[&origin],
                Vec::new(),
            )?);
        }
        tabs.push(w.container(ContainerKind::Vertical, "waterfall", &views, None, None)?);
    }
    if r.has_bode {
        let v = w.view(
            "2D",
            "Bode image (the diagonal pairs, as bode_*.png)",
            "/transmissibility/bode",
            &["+ /transmissibility/bode"],
            Vec::new(),
        )?;
        tabs.push(w.container(ContainerKind::Vertical, "Bode", &[v], None, None)?);
    }
    // Run info.
    let info = w.view(
        "TextDocument",
        "about this recording",
        "/info",
        &["+ /info"],
        Vec::new(),
    )?;
    let series = meta.time_series;
    let mut run_info = vec![info];
    if series {
        run_info.push(w.view(
            "TextLog",
            "events (start, settle, end)",
            "/events",
            &["+ /events"],
            Vec::new(),
        )?);
    }
    run_info.push(w.view(
        "TextDocument",
        "scenario",
        "/info/scenario",
        &["+ /info/scenario"],
        Vec::new(),
    )?);
    let run_info_shares: &[f32] = if series {
        &[2.0, 1.0, 2.0]
    } else {
        &[2.0, 2.0]
    };
    tabs.push(w.container(
        ContainerKind::Vertical,
        "run info",
        &run_info,
        Some(run_info_shares),
        None,
    )?);
    let tabs = w.container(ContainerKind::Tabs, "plots", &tabs, None, Some(0))?;
    // The 3D view: the eye frames the isolator.
    let (c, radius) = mvis_record::scene::extent(meta);
    let dir = nalgebra::Vector3::new(1.0, -1.3, 0.8).normalize();
    let eye = c + dir * (3.6 * radius);
    let eye = EyeControls3D::new()
        .with_kind(Eye3DKind::Orbital)
        .with_position(rerun::components::Position3D::new(
            eye.x as f32,
            eye.y as f32,
            eye.z as f32,
        ))
        .with_look_target(rerun::components::Position3D::new(
            c.x as f32, c.y as f32, c.z as f32,
        ))
        .with_eye_up(rerun::components::Vector3D::from([0.0f32, 0.0, 1.0]));
    let o = meta.options;
    let scene_title = if series {
        format!(
            "payload ×{} vs base, < {:.0} Hz",
            o.magnification,
            o.scene_rate_hz / 5.0
        )
    } else {
        "the isolator at rest (no time series)".to_string()
    };
    let mut root_children = Vec::new();
    if o.channels.contains(mvis_record::Channels::SCENE) {
        root_children.push(w.view(
            "3D",
            &scene_title,
            "/world",
            &["+ /world/**"],
            vec![("EyeControls3D", &eye)],
        )?);
    }
    root_children.push(tabs);
    let shares: &[f32] = if root_children.len() == 2 {
        &[0.45, 0.55]
    } else {
        &[1.0]
    };
    let root = w.container(
        ContainerKind::Horizontal,
        "mvis",
        &root_children,
        Some(shares),
        None,
    )?;
    w.finish(&root, "sim_time")
}
