//! Farthest point sampling and ball query on point sets whose answers are known.

use subdiff_diffusion::{ball_query, farthest_point_sampling};

/// Trains `params` for `steps` AdamW steps (learning rate 1e-2) on `loss`: the loss before and
/// after.
fn fit(
    params: &subdiff_nn::Params,
    steps: usize,
    loss: impl Fn() -> candle_core::Tensor,
) -> (f32, f32) {
    let adam = subdiff_nn::AdamWConfig {
        learning_rate: 1e-2,
        ..Default::default()
    };
    let mut optimizer = subdiff_nn::AdamW::new(adam, params).unwrap();
    let first = loss().to_scalar::<f32>().unwrap();
    for _ in 0..steps {
        optimizer.step(params, &loss().backward().unwrap()).unwrap();
    }
    (first, loss().to_scalar::<f32>().unwrap())
}

#[test]
fn farthest_point_sampling_spreads_out_and_breaks_ties_by_index() {
    // Eleven points on a line, 1 apart: 0, then the far end, the middle, then the first of the
    // points 2 away from every chosen one (2 before 3, 7 and 8), then 7.
    let line: Vec<[f32; 3]> = (0..=10).map(|i| [i as f32, 0.0, 0.0]).collect();
    assert_eq!(farthest_point_sampling(&line, 5), [0, 10, 5, 2, 7]);
    // The corners of a unit cube and its centre: from corner 0 the opposite corner comes next,
    // and asking for more points than there are gives each once.
    let mut cube: Vec<[f32; 3]> = (0..8)
        .map(|i| [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32])
        .collect();
    cube.push([0.5; 3]);
    let all = farthest_point_sampling(&cube, 20);
    assert_eq!(&all[..2], [0, 7]);
    let mut sorted = all.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, (0..9).collect::<Vec<_>>());
    assert_eq!(
        *all.last().unwrap(),
        8,
        "the centre is nearest to everything: last"
    );
    assert!(farthest_point_sampling(&[], 3).is_empty());
}

#[test]
fn ball_query_groups_neighbours_in_index_order_and_fills_short_groups() {
    // A 3 × 3 grid, 1 apart: index 3·y + x.
    let grid: Vec<[f32; 3]> = (0..9)
        .map(|i| [(i % 3) as f32, (i / 3) as f32, 0.0])
        .collect();
    let centers = [[1.0, 1.0, 0.0], [0.0, 0.0, 0.0], [10.0, 10.0, 0.0]];
    let groups = ball_query(&grid, &centers, 1.0, 5);
    // The centre's four neighbours at exactly the radius, and itself.
    assert_eq!(groups[0], [1, 3, 4, 5, 7]);
    // A corner has itself and two neighbours; the first fills the rest.
    assert_eq!(groups[1], [0, 1, 3, 0, 0]);
    // Nothing within reach: the nearest point, k times.
    assert_eq!(groups[2], [8; 5]);
    // At most k, the first in index order.
    assert_eq!(ball_query(&grid, &centers[..1], 1.0, 2), [vec![1, 3]]);
}

#[test]
fn the_scene_volume_is_the_truncated_distance_on_a_grid_spanning_the_box() {
    use subdiff_diffusion::SceneVolume;
    use subdiff_sdf::{Scene, Shape};
    // The floor under a 1 × 0.5 × 0.25 m box, 5 nodes along x: 0.25 m apart, so 3 along y
    // and 2 along z; the distance is z, truncated at 0.2 m.
    let floor = Scene::new(vec![Shape::Plane {
        normal: [0.0, 0.0, 1.0],
        offset: 0.0,
    }])
    .unwrap();
    let volume = SceneVolume::new(&floor, &spec([0.0; 3], [1.0, 0.5, 0.25], 5, 0.2)).unwrap();
    assert_eq!(volume.dims, [5, 3, 2]);
    for (n, &v) in volume.values.iter().enumerate() {
        let expected = if n % 2 == 0 { 0.0 } else { 1.0 };
        assert!((v - expected).abs() < 1e-6, "node {n}: {v}");
    }
    // A ball of 10 cm at the centre of a 1 m cube: −1 at its centre node, 1 at the corners.
    let ball = Scene::new(vec![Shape::Sphere {
        center: [0.5; 3],
        radius: 0.1,
    }])
    .unwrap();
    let volume = SceneVolume::new(&ball, &spec([0.0; 3], [1.0; 3], 11, 0.1)).unwrap();
    assert_eq!(volume.dims, [11; 3]);
    let at = |i: usize, j: usize, k: usize| volume.values[(i * 11 + j) * 11 + k];
    assert_eq!((at(5, 5, 5), at(0, 0, 0)), (-1.0, 1.0));
    assert!(SceneVolume::new(&ball, &spec([0.0; 3], [1.0; 3], 1, 0.1)).is_err());
    assert!(SceneVolume::new(&ball, &spec([0.0; 3], [0.0, 1.0, 1.0], 11, 0.1)).is_err());
}

fn spec(
    min: [f64; 3],
    max: [f64; 3],
    nodes: usize,
    truncation: f64,
) -> subdiff_diffusion::VolumeSpec {
    subdiff_diffusion::VolumeSpec {
        min,
        max,
        nodes,
        truncation,
    }
}

#[test]
fn the_scene_cnn_learns_where_an_obstacle_is() {
    use candle_core::{Device, Tensor};
    use subdiff_diffusion::{SceneCnn, SceneCnnConfig, SceneVolume, VolumeSpec};
    use subdiff_nn::Params;
    use subdiff_sdf::{Scene, Shape};
    // Eight scenes of one ball at x from 0.2 to 0.8 m: the encoder (its feature the
    // prediction) learns x from the volume alone.
    let device = Device::Cpu;
    let xs: Vec<f64> = (0..8).map(|i| 0.2 + 0.6 * i as f64 / 7.0).collect();
    let mut values = Vec::new();
    for &x in &xs {
        let ball = Scene::new(vec![Shape::Sphere {
            center: [x, 0.5, 0.5],
            radius: 0.15,
        }])
        .unwrap();
        let volume = SceneVolume::new(
            &ball,
            &VolumeSpec {
                nodes: 16,
                truncation: 0.3,
                ..VolumeSpec::over([0.0; 3], [1.0; 3])
            },
        )
        .unwrap();
        assert_eq!(volume.dims, [16; 3]);
        values.extend(volume.values);
    }
    let volumes = Tensor::from_vec(values, (8, 1, 16, 16, 16), &device).unwrap();
    let targets: Vec<f32> = xs.iter().map(|x| ((x - 0.5) * 4.0) as f32).collect();
    let targets = Tensor::from_vec(targets, (8, 1), &device).unwrap();
    let config = SceneCnnConfig {
        channels: vec![4, 8],
        groups: 2,
        feature: 1,
    };
    let mut params = Params::new(3, &device);
    let cnn = SceneCnn::new(&config, &mut params, "scene").unwrap();
    assert_eq!(cnn.forward(&volumes).unwrap().dims(), [8, 1]);
    let (first, last) = fit(&params, 150, || {
        let error = (cnn.forward(&volumes).unwrap() - &targets).unwrap();
        error.sqr().unwrap().mean_all().unwrap()
    });
    assert!(last < 0.05 * first.max(0.1), "loss {first} -> {last}");
    assert!(
        SceneCnn::new(
            &SceneCnnConfig {
                groups: 3,
                ..config
            },
            &mut Params::new(0, &device),
            "bad"
        )
        .is_err()
    );
}

#[test]
fn point_clouds_span_the_keypoints_segments_and_quadrilaterals() {
    use subdiff_diffusion::{CloudSpec, point_distances};
    use subdiff_sdf::{Scene, Shape};
    // Three keypoints on the x axis, 0.1 m apart: a chain of two segments of 3 points each.
    let chain = CloudSpec::chain(3, 3);
    chain.validate(3).unwrap();
    let keypoints = [0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.2, 0.0, 0.0];
    let xs: Vec<f32> = chain.points(&keypoints).iter().map(|p| p[0]).collect();
    let expected = [0.0, 0.05, 0.1, 0.1, 0.15, 0.2];
    assert!(
        xs.iter().zip(expected).all(|(x, e)| (x - e).abs() < 1e-6),
        "{xs:?}"
    );
    // A unit square's corners in order: a 3 × 3 grid on it, its centre at the middle.
    let square = CloudSpec {
        quads: vec![[0, 1, 2, 3]],
        per_side: 3,
        ..CloudSpec::default()
    };
    let corners = [0.0, 0.0, 0.5, 1.0, 0.0, 0.5, 1.0, 1.0, 0.5, 0.0, 1.0, 0.5];
    let points = square.points(&corners);
    assert_eq!(points.len(), square.len());
    assert_eq!(points[4], [0.5, 0.5, 0.5]);
    assert!(
        points
            .iter()
            .all(|p| p[2] == 0.5 && (0.0..=1.0).contains(&p[0]))
    );
    // Their distances to a floor are their heights; a spec naming a missing keypoint fails.
    let floor = Scene::new(vec![Shape::Plane {
        normal: [0.0, 0.0, 1.0],
        offset: 0.0,
    }])
    .unwrap();
    assert!(
        point_distances(&points, &floor)
            .iter()
            .all(|&d| (d - 0.5).abs() < 1e-6)
    );
    assert!(square.validate(3).is_err());
    assert!(CloudSpec::default().validate(3).is_err());
}

#[test]
fn pointnet_learns_a_clouds_clearance_from_its_points_distances() {
    use candle_core::{Device, Tensor};
    use subdiff_diffusion::{CloudSpec, PointNet, PointNetConfig, SetAbstraction, point_distances};
    use subdiff_nn::Params;
    use subdiff_sdf::{Scene, Shape};
    // Sixteen five-keypoint chains placed about a ball; the target is the chain's clearance
    // (its smallest distance to the ball), which the max-pooled levels can read off the
    // points' distances.
    let device = Device::Cpu;
    let ball = Scene::new(vec![Shape::Sphere {
        center: [0.0; 3],
        radius: 0.1,
    }])
    .unwrap();
    let spec = CloudSpec::chain(5, 5);
    let mut clouds = Vec::new();
    let (mut features, mut targets) = (Vec::new(), Vec::new());
    for i in 0..16 {
        let t = i as f32;
        let start = [
            0.3 * (1.7 * t).sin(),
            0.3 * (1.1 * t).cos(),
            0.2 * (0.7 * t).sin(),
        ];
        let keypoints: Vec<f32> = (0..5)
            .flat_map(|k| {
                let k = k as f32;
                [
                    start[0] + 0.05 * k,
                    start[1] - 0.03 * k * (t * 0.3).cos(),
                    start[2],
                ]
            })
            .collect();
        let points = spec.points(&keypoints);
        let distances = point_distances(&points, &ball);
        targets.push(distances.iter().copied().fold(f32::INFINITY, f32::min) * 4.0);
        features.extend(distances.iter().map(|d| d * 4.0));
        clouds.push(points);
    }
    let n = spec.len();
    let features = Tensor::from_vec(features, (16, n, 1), &device).unwrap();
    let targets = Tensor::from_vec(targets, (16, 1), &device).unwrap();
    let config = PointNetConfig {
        levels: vec![SetAbstraction {
            centers: 8,
            radius: 0.1,
            neighbours: 4,
            widths: vec![8, 16],
        }],
        global: vec![16, 1],
    };
    let mut params = Params::new(5, &device);
    let net = PointNet::new(&config, 1, &mut params, "local").unwrap();
    let out = net.forward(&clouds, &features).unwrap();
    assert_eq!(out.dims(), [16, 1]);
    // The same clouds give the same bits.
    let again = net.forward(&clouds, &features).unwrap();
    assert_eq!(
        out.to_vec2::<f32>().unwrap(),
        again.to_vec2::<f32>().unwrap()
    );
    let (first, last) = fit(&params, 200, || {
        let error = (net.forward(&clouds, &features).unwrap() - &targets).unwrap();
        error.sqr().unwrap().mean_all().unwrap()
    });
    assert!(last < 0.1 * first, "loss {first} -> {last}");
    assert!(net.forward(&clouds[..3], &features).is_err());
}
