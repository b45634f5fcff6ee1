//! Frequency plots drawn as static 2D line strips on a log-frequency axis.
//!
//! Rerun's time-series views follow the global timeline, so a curve over frequency logged on
//! its own timeline shows nothing while the time panel is on `sim_time` (the old
//! transmissibility tab opened empty). Static 2D geometry shows on every timeline: x is
//! [`X_PER_DECADE`]·log10(f), y is −[`Y_PER_UNIT`]·value (Rerun's 2D y axis points down),
//! with grid lines and labels drawn alongside.

use rerun::{LineStrips2D, Points2D, RecordingStream, RecordingStreamResult};

/// Horizontal extent of a frequency decade (2D scene units).
pub const X_PER_DECADE: f64 = 200.0;
/// Vertical extent of one unit of the value (dB or deg).
pub const Y_PER_UNIT: f64 = 3.0;

/// A plot's axes.
#[derive(Clone, Copy, Debug)]
pub struct Axes {
    /// Frequency range \[Hz\] (positive).
    pub f_hz: [f64; 2],
    /// Value range (dB or deg), bottom to top.
    pub value: [f64; 2],
    /// Spacing of the horizontal grid lines (in value units).
    pub value_step: f64,
    /// Unit shown on the value labels.
    pub unit: &'static str,
    /// Vertical extent of one unit of the value (2D scene units; [`Y_PER_UNIT`] unless a
    /// wide, short view needs a flatter plot).
    pub y_per_unit: f64,
}

impl Axes {
    /// Frequency and values to 2D scene coordinates.
    pub fn xy(&self, f_hz: f64, value: f64) -> [f32; 2] {
        let v = value.clamp(self.value[0], self.value[1]);
        [
            (X_PER_DECADE * f_hz.log10()) as f32,
            (-self.y_per_unit * v) as f32,
        ]
    }

    /// Axes for the given frequencies and values: whole decades, the value range rounded
    /// out to `step`, at most `span` units tall (the top kept).
    pub fn fit(freqs: &[f64], values: &[f64], step: f64, span: f64, unit: &'static str) -> Self {
        let fpos = freqs.iter().copied().filter(|f| *f > 0.0 && f.is_finite());
        let (lo, hi) = fpos.fold((f64::INFINITY, 0.0f64), |(a, b), f| (a.min(f), b.max(f)));
        let (lo, hi) = if lo.is_finite() && hi > 0.0 {
            (
                10f64.powf(lo.log10().floor()),
                10f64.powf(hi.log10().ceil().max(lo.log10().floor() + 1.0)),
            )
        } else {
            (1.0, 10.0)
        };
        let fin = values.iter().copied().filter(|v| v.is_finite());
        let (vmin, vmax) = fin.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        let (mut vmin, vmax) = if vmin.is_finite() {
            ((vmin / step).floor() * step, (vmax / step).ceil() * step)
        } else {
            (-step, step)
        };
        if vmax - vmin > span {
            vmin = vmax - span;
        }
        let vmax = if vmax <= vmin { vmin + step } else { vmax };
        Self {
            f_hz: [lo, hi],
            value: [vmin, vmax],
            value_step: step,
            unit,
            y_per_unit: Y_PER_UNIT,
        }
    }
}

fn frequency_label(f: f64) -> String {
    if f >= 1000.0 {
        format!("{} kHz", f / 1000.0)
    } else {
        format!("{f} Hz")
    }
}

/// Logs the grid of `axes` at `entity` (lines) and `entity/labels`.
pub fn log_grid(rec: &RecordingStream, entity: &str, axes: &Axes) -> RecordingStreamResult<()> {
    let mut major = Vec::new();
    let mut minor = Vec::new();
    let mut label_at = Vec::new();
    let mut labels = Vec::new();
    let d0 = axes.f_hz[0].log10().round() as i32;
    let d1 = axes.f_hz[1].log10().round() as i32;
    let (v0, v1) = (axes.value[0], axes.value[1]);
    for d in d0..=d1 {
        let f = 10f64.powi(d);
        major.push(vec![axes.xy(f, v0), axes.xy(f, v1)]);
        let [x, y] = axes.xy(f, v0);
        label_at.push([x, y]);
        labels.push(frequency_label(f));
        if d < d1 {
            for m in 2..10 {
                let fm = f * f64::from(m);
                minor.push(vec![axes.xy(fm, v0), axes.xy(fm, v1)]);
            }
        }
    }
    let n = ((v1 - v0) / axes.value_step).round() as i64;
    for k in 0..=n {
        let v = v0 + k as f64 * axes.value_step;
        major.push(vec![axes.xy(axes.f_hz[0], v), axes.xy(axes.f_hz[1], v)]);
        // Rerun draws a point's label just below the point: each value label hangs from a
        // visible tick at the left end of its grid line (a label placed beside the line read
        // as half a division lower, inflating the values read against it).
        let [x, y] = axes.xy(axes.f_hz[0], v);
        label_at.push([x - 45.0, y]);
        labels.push(format!("{v} {}", axes.unit));
        major.push(vec![[x - 45.0, y], [x, y]]);
    }
    rec.log_static(
        format!("{entity}/major"),
        &LineStrips2D::new(major)
            .with_colors([[110u8, 110, 110, 255]])
            .with_radii([0.6f32]),
    )?;
    rec.log_static(
        format!("{entity}/minor"),
        &LineStrips2D::new(minor)
            .with_colors([[60u8, 60, 60, 255]])
            .with_radii([0.4f32]),
    )?;
    rec.log_static(
        format!("{entity}/labels"),
        &Points2D::new(label_at)
            .with_labels(labels)
            .with_radii([1.5f32])
            .with_colors([[200u8, 200, 200, 255]])
            .with_show_labels(true),
    )?;
    Ok(())
}

/// Logs one curve (frequency, value) at `entity`, split where the value is not finite or
/// the frequency not positive.
pub fn log_curve(
    rec: &RecordingStream,
    entity: &str,
    axes: &Axes,
    f_hz: &[f64],
    value: &[f64],
    color: [u8; 3],
    label: &str,
) -> RecordingStreamResult<()> {
    let mut strips: Vec<Vec<[f32; 2]>> = vec![Vec::new()];
    for (f, v) in f_hz.iter().zip(value) {
        if *f > 0.0 && f.is_finite() && v.is_finite() {
            if let Some(s) = strips.last_mut() {
                s.push(axes.xy(*f, *v));
            }
        } else if strips.last().is_some_and(|s| !s.is_empty()) {
            strips.push(Vec::new());
        }
    }
    strips.retain(|s| !s.is_empty());
    log_strips(rec, entity, strips, color, label)
}

/// Logs line strips at `entity`, each `color` and labelled `label` (shown on hover).
fn log_strips(
    rec: &RecordingStream,
    entity: &str,
    strips: Vec<Vec<[f32; 2]>>,
    color: [u8; 3],
    label: &str,
) -> RecordingStreamResult<()> {
    let n = strips.len();
    rec.log_static(
        entity,
        &LineStrips2D::new(strips)
            .with_colors(vec![[color[0], color[1], color[2], 255]; n])
            .with_radii([1.0f32])
            .with_labels(vec![label.to_string(); n])
            .with_show_labels(false),
    )
}

/// Logs a ring around each point (frequency, value) at `entity`, labelled `label` (a point
/// that is not finite, or at no positive frequency, is left out): hollow, so that the curve
/// under it stays visible.
pub fn log_rings(
    rec: &RecordingStream,
    entity: &str,
    axes: &Axes,
    f_hz: &[f64],
    value: &[f64],
    color: [u8; 3],
    label: &str,
) -> RecordingStreamResult<()> {
    const RADIUS: f32 = 6.0;
    const SIDES: usize = 16;
    let rings: Vec<Vec<[f32; 2]>> = f_hz
        .iter()
        .zip(value)
        .filter(|(f, v)| **f > 0.0 && f.is_finite() && v.is_finite())
        .map(|(f, v)| {
            let [x, y] = axes.xy(*f, *v);
            (0..=SIDES)
                .map(|k| {
                    let a = std::f32::consts::TAU * k as f32 / SIDES as f32;
                    [x + RADIUS * a.cos(), y + RADIUS * a.sin()]
                })
                .collect()
        })
        .collect();
    log_strips(rec, entity, rings, color, label)
}

/// Logs vertical marks at the frequencies with their labels (the expected lines).
pub fn log_marks(
    rec: &RecordingStream,
    entity: &str,
    axes: &Axes,
    marks: &[(f64, String)],
) -> RecordingStreamResult<()> {
    let mut strips = Vec::new();
    let mut at = Vec::new();
    let mut labels = Vec::new();
    for (f, label) in marks {
        if !(*f > 0.0 && f.is_finite()) {
            continue;
        }
        strips.push(vec![axes.xy(*f, axes.value[0]), axes.xy(*f, axes.value[1])]);
        // Staggered in four rows above the plot, so that neighbouring lines' labels do not
        // pile into one block.
        let [x, y] = axes.xy(*f, axes.value[1]);
        at.push([x, y - 12.0 - 18.0 * (at.len() % 4) as f32]);
        labels.push(label.clone());
    }
    rec.log_static(
        entity,
        &LineStrips2D::new(strips)
            .with_colors([[80u8, 170, 255, 150]])
            .with_radii([0.5f32]),
    )?;
    rec.log_static(
        format!("{entity}/labels"),
        &Points2D::new(at)
            .with_labels(labels)
            .with_radii([0.1f32])
            .with_colors([[120u8, 190, 255, 255]])
            // Lines a few hertz apart piled their labels into one unreadable block: the
            // labels show on hover (and the lines are listed in the disturbance's outputs).
            .with_show_labels(false),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_fit_whole_decades_and_keep_the_top() {
        let a = Axes::fit(
            &[0.0, 3.0, 450.0],
            &[12.0, -250.0, f64::NEG_INFINITY],
            20.0,
            120.0,
            "dB",
        );
        assert_eq!(a.f_hz, [1.0, 1000.0]);
        assert_eq!(a.value, [-100.0, 20.0]);
        let [x, y] = a.xy(100.0, -400.0);
        assert_eq!(x, 400.0);
        assert_eq!(y, 300.0, "clamped to the bottom");
    }
}
