//! The SVG of a run, like the paper's Fig. 15: the sensed paths over the pool, the cameras'
//! regions and boundaries, the goals and any virtual obstacles.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use flotilla_physics::camera::paper_rig;
use flotilla_physics::Rect;

use super::scenario::Marks;

const PX_PER_M: f64 = 80.0;
const MARGIN_PX: f64 = 20.0;
const COLOURS: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

/// The picture of `pool` with `paths` (by boat, world metres) and `marks`.
pub fn render(pool: &Rect, paths: &BTreeMap<u32, Vec<(f64, f64)>>, marks: &Marks) -> String {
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
    for &(x, y) in &marks.goals {
        let _ = writeln!(
            svg,
            r##"<circle cx="{:.1}" cy="{:.1}" r="6" fill="none" stroke="#000"/>"##,
            px(x),
            py(y)
        );
    }
    for (&boat, path) in paths {
        let colour = COLOURS[boat as usize % COLOURS.len()];
        let points: Vec<String> = path
            .iter()
            .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
            .collect();
        let _ = writeln!(
            svg,
            r#"<polyline fill="none" stroke="{colour}" stroke-width="1.5" points="{}"/>"#,
            points.join(" ")
        );
        if let Some(&(x, y)) = path.first() {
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
    fn every_path_camera_boundary_and_goal_is_drawn() {
        let pool = Rect::centred(0.0, 0.0, 12.8, 3.7);
        let paths = BTreeMap::from([(0, vec![(-5.0, 0.0), (5.0, 0.0)]), (1, vec![(-5.0, 1.0)])]);
        let marks = Marks {
            goals: vec![(4.0, 0.0), (4.0, 1.0)],
            virtual_obstacles: vec![Rect::centred(0.0, 0.0, 1.0, 1.0)],
        };
        let svg = render(&pool, &paths, &marks);
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert_eq!(svg.matches("<circle").count(), 2);
        assert_eq!(svg.matches("<line").count(), 3);
        // Pool, four cameras, one obstacle.
        assert_eq!(svg.matches("<rect").count(), 6);
        // x = -5 m is 1.4 m from the pool's west wall.
        assert!(svg.contains(&format!("{:.1},", MARGIN_PX + 1.4 * PX_PER_M)));
    }
}
