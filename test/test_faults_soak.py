"""Soak (issue 7): the full pipeline at camera rate for 10 minutes, memory and latency sampled.
Slow: excluded from the default run (pytest.ini); run with ``pytest -m slow test/test_faults_soak.py``."""
import json

import pytest


@pytest.mark.slow
def test_ten_minute_soak_memory_and_latency_stay_bounded(processes, ros_domain_id, tmp_path):
    out = tmp_path / 'soak.json'
    bench = processes.script('garment-insertion', 'bench', 'pipeline', '--untrained-model', '--duration', 600,
                             '--sample-period', 30, '--domain-id', ros_domain_id, '--json', out)
    assert bench.wait(timeout_s=900) == 0, bench.output[-3000:]
    result = json.loads(out.read_text())
    print(json.dumps({k: result[k] for k in ('targets', 'episodes', 'median_ms', 'p95_ms', 'memory_growth_mb',
                                             'latency_p95_ms_per_period')}, indent=1))
    assert result['targets'] > 100
    # Growth after warm-up: a leak of one message per frame would be tens of MB over 6000 frames.
    assert all(growth < 50.0 for growth in result['memory_growth_mb'].values()), result['memory_growth_mb']
    periods = result['latency_p95_ms_per_period']
    assert max(periods[-3:]) < 3 * max(min(periods), 1.0), periods  # no creeping slow-down
