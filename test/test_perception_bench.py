"""`garment-insertion bench perception` returns rows the dispatcher can write as a JSON list."""
import argparse
import json

from garment_insertion_ros.perception import bench


def test_bench_rows_cover_both_resolutions_and_the_mls_comparison():
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    rows = bench.run(parser.parse_args(['--frames', '2']))
    assert isinstance(rows, list) and all(isinstance(row, dict) for row in rows)
    json.dumps(rows)
    frames = {(row['resolution'], row['contour']) for row in rows if row['bench'] == 'frame'}
    assert frames == {('320x240', 'midline'), ('320x240', 'inner'), ('640x480', 'midline'), ('640x480', 'inner')}
    for row in rows:
        if row['bench'] == 'frame':
            assert row['median_ms'] > 0 and row['mean_error_mm'] < (1.5 if row['contour'] == 'midline' else 20)
    mls = [row for row in rows if row['bench'] == 'mls_vs_pcl']
    assert {row['cloud'] for row in mls} == {'noisy_plane', 'noisy_sphere', 'opening_contour_640x480'}
    for row in mls:
        assert row['rms_ours_mm'] <= row['rms_input_mm']
        assert 'pcl' in row or row['mean_displacement_ours_vs_pcl_mm'] < 0.5


def test_accuracy_bench_rows_have_the_issue_columns_and_meet_the_realistic_goals():
    """`garment-insertion bench perception-accuracy` (one scene, one short episode here)."""
    from garment_insertion_ros.perception import accuracy
    parser = argparse.ArgumentParser()
    accuracy.add_arguments(parser)
    rows = accuracy.run(parser.parse_args(['--scenarios', 'jacket_hand', '--levels', 'realistic',
                                           '--garments', 'red,two_tone', '--episodes', '1', '--steps', '2']))
    json.dumps(rows)
    assert [(row['garment'], row['colour_ranges']) for row in rows] == [('red', 'shipped'), ('two_tone', 'calibrated')]
    for row in rows:
        assert {'scenario', 'artefacts', 'garment', 'frames', 'median_error_mm', 'p90_error_mm', 'gross_frames',
                'no_output_frames', 'body_mean_error_mm', 'body_p90_error_mm'} <= set(row)
        assert row['frames'] == 2 and row['gross_frames'] == 0 and row['no_output_frames'] == 0
        assert row['median_error_mm'] <= 5.0 and row['body_mean_error_mm'] <= 8.0 and row['body_p90_error_mm'] <= 15.0
