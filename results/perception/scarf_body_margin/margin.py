"""The body cloud's clearance margin per scene with 256 and 1024 points (results/perception/README.md, "what the
scarf loses with perception"): PYTHONPATH=. .venv/bin/python results/perception/scarf_body_margin/margin.py"""
import dataclasses, numpy as np
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.perception.config import PerceptionConfig
from garment_insertion_ros.perception.pipeline import PerceptionPipeline
from garment_insertion_ros.perception.sim_frames import render_realistic
from garment_insertion_ros.perception.body import clearance_margin
for scenario in ('gown_head', 'scarf_head', 'sleeve_hand', 'jacket_hand'):
    ref = evaluate.resolve_scenarios(scenario)[0]
    print(ref); env = evaluate._env_for(ref[1] if isinstance(ref, tuple) else ref)[1]
    env.reset(seed=1)
    frame = render_realistic(env, 'realistic', rng=np.random.default_rng(0), before_garment=True)
    for n in (256, 1024):
        config = PerceptionConfig.from_yaml()
        config = dataclasses.replace(config, body=dataclasses.replace(config.body, num_points=n))
        body = PerceptionPipeline(config).capture_body(frame.rgb, frame.depth, frame.intrinsics)
        print(scenario, n, f'margin {clearance_margin(body, config.body) * 1000:.1f} mm', flush=True)
