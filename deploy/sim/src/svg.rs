//! The SVG of a run, like the paper's Fig. 15: the sensed paths over the pool, the cameras'
//! regions and boundaries, the goals, any virtual obstacles, and the modules of the final
//! structure (land-anchored pieces darker).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use flotilla_model::paper_rig;
use flotilla_model::{Pose2, Rect};
use flotilla_planning::ModuleSize;

use super::scenario::Marks;

const PX_PER_M: f64 = 80.0;
const MARGIN_PX: f64 = 20.0;
const COLOURS: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

/// The picture of `pool` with `paths` (by boat, each boat's in pieces; world metres), `marks`
/// and the module footprints of `structure`.
pub fn render(
    pool: &Rect,
    paths: &BTreeMap<u32, Vec<Vec<(f64, f64)>>>,
    marks: &Marks,
    structure: &[Pose2],
) -> String {
    let width = (pool.max_x - pool.min_x) * PX_PER_M + 2.0 * MARGIN_PX;
    let height = (pool.max_y - pool.min_y) * PX_PER_M + 2.0 * MARGIN_PX;
    // World y points up, SVG y down.
    let px = |x: f64| MARGIN_PX + (x - pool.min_x) * PX_PER_M;
    let py = |y: f64| MARGIN_PX + (pool.max_y - y) * PX_PER_M;
    let rect = |svg: &mut String, r: &Rect, style: &str| {
        let _ = writeln!(
            svg,
            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" {style}/>"#,
            px(r.min_x),
            py(r.max_y),
            (r.max_x - r.min_x) * PX_PER_M,
            (r.max_y - r.min_y) * PX_PER_M
        );
    };
    let mut svg = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" font-family="sans-serif" font-size="11">"#
    );
    svg.push('\n');
    rect(&mut svg, pool, r##"fill="#eef5fb" stroke="#333""##);
    for camera in paper_rig(false) {
        rect(
            &mut svg,
            &camera.coverage,
            r##"fill="none" stroke="#999" stroke-dasharray="4 3""##,
        );
        let _ = writeln!(
            svg,
            r##"<text x="{:.1}" y="{:.1}" fill="#666">camera {}</text>"##,
            px(camera.coverage.min_x) + 4.0,
            py(pool.min_y) - 4.0,
            camera.id
        );
    }
    for boundary in [-3.0, 0.0, 3.0] {
        let _ = writeln!(
            svg,
            r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#555"/>"##,
            py(pool.max_y),
            py(pool.min_y),
            x = px(boundary)
        );
    }
    for obstacle in &marks.virtual_obstacles {
        rect(
            &mut svg,
            obstacle,
            r##"fill="#f4cccc" stroke="#c00" stroke-dasharray="2 2""##,
        );
    }
    let module = ModuleSize::POOL;
    let footprint = |svg: &mut String, pose: &Pose2, style: &str| {
        // SVG rotates clockwise in its y-down frame: world headings turn the other way.
        let _ = writeln!(
            svg,
            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" transform="rotate({:.2} {:.1} {:.1})" {style}/>"#,
            px(pose.x) - module.length * PX_PER_M / 2.0,
            py(pose.y) - module.width * PX_PER_M / 2.0,
            module.length * PX_PER_M,
            module.width * PX_PER_M,
            -pose.heading.to_degrees(),
            px(pose.x),
            py(pose.y)
        );
    };
    for piece in &marks.anchored {
        footprint(&mut svg, piece, r##"fill="#8a7f70" stroke="#333""##);
    }
    for pose in structure {
        footprint(&mut svg, pose, r##"fill="#d9c9a3" stroke="#6b5a36""##);
    }
    for &(x, y) in &marks.goals {
        let _ = writeln!(
            svg,
            r##"<circle cx="{:.1}" cy="{:.1}" r="6" fill="none" stroke="#000"/>"##,
            px(x),
            py(y)
        );
    }
    for (&boat, pieces) in paths {
        let colour = COLOURS[boat as usize % COLOURS.len()];
        for piece in pieces.iter().filter(|p| !p.is_empty()) {
            let points: Vec<String> = piece
                .iter()
                .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
                .collect();
            let _ = writeln!(
                svg,
                r#"<polyline fill="none" stroke="{colour}" stroke-width="1.5" points="{}"/>"#,
                points.join(" ")
            );
        }
        if let Some(&(x, y)) = pieces.iter().find_map(|p| p.first()) {
            let _ = writeln!(
                svg,
                r#"<text x="{:.1}" y="{:.1}" fill="{colour}">{boat}</text>"#,
                px(x) - 12.0,
                py(y) + 4.0
            );
        }
    }
    svg.push_str("</svg>\n");
    svg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_path_camera_boundary_goal_and_module_is_drawn() {
        let pool = Rect::centred(0.0, 0.0, 12.8, 3.7);
        let paths = BTreeMap::from([
            (0, vec![vec![(-5.0, 0.0), (5.0, 0.0)]]),
            (
                1,
                vec![vec![(-5.0, 1.0)], vec![], vec![(2.0, 1.0), (2.5, 1.0)]],
            ),
        ]);
        let marks = Marks {
            goals: vec![(4.0, 0.0), (4.0, 1.0)],
            virtual_obstacles: vec![Rect::centred(0.0, 0.0, 1.0, 1.0)],
            anchored: vec![Pose2::new(2.0, 1.0, 0.0)],
        };
        let svg = render(&pool, &paths, &marks, &[Pose2::new(1.0, 1.0, 0.3)]);
        assert_eq!(
            svg.matches("<polyline").count(),
            3,
            "one per non-empty piece"
        );
        assert_eq!(svg.matches("<circle").count(), 2);
        assert_eq!(svg.matches("<line").count(), 3);
        // Pool, four cameras, one obstacle, one anchored piece, one module.
        assert_eq!(svg.matches("<rect").count(), 8);
        assert_eq!(svg.matches("rotate(").count(), 2);
        // x = -5 m is 1.4 m from the pool's west wall.
        assert!(svg.contains(&format!("{:.1},", MARGIN_PX + 1.4 * PX_PER_M)));
    }
}
