"""The share of the scene camera's measured body surface each side camera sees through, at its true pose and moved
1, 2 and 5 cm (body.carve_max_conflict refuses more than 2 %): PYTHONPATH=. .venv/bin/python
results/perception/body_views/conflict_probe.py"""
exec(open('results/perception/body_views/clearance_probe.py').read().split("print('truth z range'")[0])
from garment_insertion_ros.perception.body_views import body_view, seen_empty
from garment_insertion_ros.perception.body import dense_body_cloud
pipe = PerceptionPipeline(config)
intr, exclude = pipe._body_frame(frame.rgb, frame.depth, frame.intrinsics)
_, surface, _ = dense_body_cloud(frame.depth, intr, config.body, exclude, config.depth)
for i, (rgb, depth, si, cTv) in enumerate(sides):
    _, ex = pipe._body_frame(rgb, depth, si)
    v = body_view(depth, si, cTv, config.body, config.depth, exclude=ex)
    print('view', i, 'share seen through', seen_empty(surface, v, config.body.carve_tolerance_m).mean().round(4))
    for shift in (0.01, 0.02, 0.05):
        bad = cTv.copy(); bad[:3, 3] += [0, shift, 0]
        vb = body_view(depth, si, bad, config.body, config.depth, exclude=ex)
        print('   shifted', shift, seen_empty(surface, vb, config.body.carve_tolerance_m).mean().round(4))
