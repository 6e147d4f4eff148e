"""Positions within the guard's clearance (12.75 mm) of the true scarf head that the perceived cloud with its margin
and the still-body clearance would allow, with and without carving: PYTHONPATH=. .venv/bin/python
results/perception/body_views/allowed_probe.py"""
exec(open('results/perception/body_views/clearance_probe.py').read().split("for name, sf in")[0])
GUARD, STILL = 0.01275, 0.006
for name, sf in (('scene', []), ('carved', sides)):
    body = PerceptionPipeline(config).capture_body(frame.rgb, frame.depth, frame.intrinsics, side_frames=sf)
    world = transform_points(body, frame.world_T_camera)
    m = clearance_margin(body, config.body)
    for off in (0.004, 0.008, 0.012):
        q = truth + off * n
        dtrue = nearest(truth, q); dperc = nearest(world, q)
        inside = dtrue < GUARD
        allowed = inside & (dperc - m >= GUARD + STILL)
        allowed_nostill = inside & (dperc - m >= GUARD)
        zall = truth[:, 2] - centre[2]
        task = zall >= -0.06
        z = truth[allowed_nostill, 2] - centre[2]
        print(f'{name} margin {m*1000:.1f} off {off*1000:.0f} mm: positions within the guard clearance of the true body {inside.sum()}, allowed by the perceived cloud {allowed.sum()} (without the still clearance {allowed_nostill.sum()}; their z {np.percentile(z,[0,50,100]).round(3) if len(z) else "-"}); above z -0.06: {(inside & task).sum()} within, {(allowed & task).sum()} allowed, {(allowed_nostill & task).sum()} without the still clearance')
