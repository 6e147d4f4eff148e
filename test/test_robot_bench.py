"""The fake robot benchmark produces its figures (tiny sizes: this checks the plumbing, not the speed)."""
import argparse

from garment_insertion_ros.robot import bench


def test_bench_reports_ik_planning_and_cloth_following_figures(capsys):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    result = bench.run(parser.parse_args(['--samples', '10', '--descent-steps', '1']))
    assert result['ik_samples'] == 20 and result['ik_failures'] == 0
    assert 0 < result['ik_ms_median'] <= result['ik_ms_p95']
    assert result['plan_step_ms_median'] > 0 and result['unreachable_refusal_ms_median'] > 0
    assert result['refused_commands'] == 0 and result['sim_steps'] > 0 and result['sim_steps_per_s'] > 0
    assert 'sim_steps_per_s' in capsys.readouterr().out
