//! Pictures decode to what was drawn, and runs render to frames.

use cnn::planning::{AsciiMap, CommonGoal, SimConfig, Simulator};
use cnn::render::{self, Animation, Canvas};
use cnn_testkit::Scratch;

#[test]
fn png_round_trips_through_the_decoder() {
    let mut c = Canvas::new(17, 9, [255, 255, 255]);
    c.fill_rect(2, 3, 4, 2, [10, 20, 30]);
    c.line((0, 0), (16, 8), 1, [200, 0, 0], Some((2, 2)), 0);
    c.text(1, 1, "G-X 0", 1, [0, 0, 0]);
    let scratch = Scratch::new("render-round");
    let path = scratch.join("round.png");
    c.save_png(&path).unwrap();
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (17, 9));
    assert_eq!(&buf[..info.buffer_size()], c.rgb());
    // No temporary file is left behind.
    let leftovers: Vec<_> = std::fs::read_dir(path.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn a_failed_write_leaves_no_file() {
    let c = Canvas::new(2, 2, [0, 0, 0]);
    let scratch = Scratch::new("render-failed");
    let missing = scratch.join("no-such-dir").join("x.png");
    let err = c.save_png(&missing).unwrap_err();
    assert!(err.to_string().contains("x.png"));
    assert!(!missing.exists());
}

#[test]
fn a_run_animates_frame_by_frame() {
    let w = AsciiMap::parse("0....\n.##..\n....G\n").unwrap();
    let mut sim = Simulator::new(
        &w.map,
        &w.robots,
        CommonGoal::new(w.goal.unwrap()),
        SimConfig::default(),
    )
    .unwrap();
    let report = sim.run().unwrap();
    let mut animation = Animation::new(200, 120);
    for t in 0..=report.steps {
        let frame = render::snapshot(&sim, t, "T", 12, t == report.steps);
        // The robot's square is drawn in its colour at its cell of tick t.
        let layout = render::Layout {
            x0: 8,
            y0: 30,
            cell: 12,
        };
        let (x, y) = layout.centre(sim.trajectories()[0][t]);
        assert_eq!(
            frame.get(x as usize + 1, y as usize + 1),
            Some(render::robot_colour(0)),
            "tick {t}"
        );
        animation.push(&frame, 10);
    }
    let scratch = Scratch::new("render-run");
    let path = scratch.join("run.gif");
    animation.save_gif(&path).unwrap();
    let mut decoder = gif::DecodeOptions::new()
        .read_info(std::fs::File::open(&path).unwrap())
        .unwrap();
    let mut frames = 0;
    while decoder.read_next_frame().unwrap().is_some() {
        frames += 1;
    }
    assert_eq!(frames, report.steps + 1);
}

#[test]
fn the_field_picture_grows_brighter_towards_the_goal() {
    let w = AsciiMap::parse("......\n......\n.....G\n").unwrap();
    let goal = w.goal.unwrap();
    let sim = Simulator::new(
        &w.map,
        &[(0, 0)],
        CommonGoal::new(goal),
        SimConfig::default(),
    )
    .unwrap();
    let field = sim.diffusion().solve_goal(goal).unwrap();
    let (canvas, layout) = render::field_picture(&w.map, &field, "F", 10);
    let brightness = |c: (usize, usize)| {
        let (x, y) = layout.corner(c);
        let p = canvas.get(x as usize + 2, y as usize + 2).unwrap();
        p.iter().map(|&v| u32::from(v)).sum::<u32>()
    };
    assert!(brightness(goal) > brightness((1, 3)));
    assert!(brightness((1, 3)) > brightness((0, 0)));
    // The surface draws the field's range in the colour ramp: many colours, not a blank.
    let surface = render::surface(&w.map, &field, "S", 300);
    let colours: std::collections::HashSet<_> = (0..surface.height())
        .flat_map(|y| (0..surface.width()).map(move |x| (x, y)))
        .filter_map(|(x, y)| surface.get(x, y))
        .collect();
    assert!(colours.len() >= 10, "{} colours", colours.len());
}

#[test]
fn an_animation_too_wide_for_gif_is_an_error() {
    let mut animation = Animation::new(70_000, 1);
    animation.push(&Canvas::new(70_000, 1, [0, 0, 0]), 1);
    let scratch = Scratch::new("render-wide");
    let path = scratch.join("wide.gif");
    let err = animation.save_gif(&path).unwrap_err();
    assert!(err.to_string().contains("65535"), "{err}");
    assert!(!path.exists());
}
