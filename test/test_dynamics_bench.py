"""The dynamics benchmark produces one row per implementation, size and batch (tiny sizes: this checks
the plumbing and the JSON keys, not the speed)."""
import argparse

from garment_insertion_ros.dynamics import bench, fast


def test_bench_rows_cover_every_implementation_with_the_issue_keys(capsys):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    rows = bench.run(parser.parse_args(['--sizes', '16x40', '--batches', '8', '--repeats', '1',
                                        '--min-seconds', '0', '--threads', '1']))
    assert [row['impl'] for row in rows] == ['fast', 'fast_torch', 'reference']
    for row in rows:
        assert (row['n_opening'], row['n_body'], row['batch']) == (16, 40, 8)
        assert row['candidates_per_s'] > 0 and row['matmul_gflops'] > 0
    assert rows[0]['native_attention'] == fast.native_attention_available()
    assert not rows[1]['native_attention']
    expected = 'fast: compiled attention' if fast.native_attention_available() else 'kernel is not built'
    assert expected in capsys.readouterr().out
