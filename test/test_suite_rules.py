"""The suite's own rules (conftest.py, helpers/kernel.py): which tests are `integration`, when the compiled
kernel's tests may skip, torch's thread count between tests."""
from pathlib import Path

import torch

from helpers.kernel import missing_kernel_reason

pytest_plugins = ['pytester']
CONFTEST = Path(__file__).resolve().parent / 'conftest.py'


def test_a_test_on_a_ros_domain_is_marked_integration(request, ros_domain_id):
    assert request.node.get_closest_marker('integration') is not None


def test_a_plain_unit_test_is_not_marked_integration(request):
    assert request.node.get_closest_marker('integration') is None


def test_the_kernel_tests_skip_only_in_an_unbuilt_source_tree_or_when_allowed(tmp_path):
    checkout = tmp_path / 'src' / 'garment_insertion_ros'
    (checkout / 'garment_insertion_ros').mkdir(parents=True)
    (checkout / 'package.xml').write_text('<package/>')
    package = checkout / 'garment_insertion_ros'
    installed = tmp_path / 'install' / 'lib' / 'python3.11' / 'site-packages' / 'garment_insertion_ros'
    installed.mkdir(parents=True)

    # `colcon test` after a plain build imports a source tree that no build touched: skip, saying so.
    assert 'not built in the source tree' in missing_kernel_reason(package, False, editable=set())
    # The editable install (`make setup`) and every install build it: missing there is a failure.
    assert missing_kernel_reason(package, False, editable={checkout.resolve()}) is None
    assert missing_kernel_reason(installed, False, editable=set()) is None
    assert 'GIR_ALLOW_MISSING_KERNEL' in missing_kernel_reason(installed, True, editable=set())


def test_torch_threads_set_by_one_test_are_put_back_for_the_next(pytester):
    """conftest.py's fixtures in a run of their own: a test that sets torch's thread count does not change
    it for the next test, and torch_single_thread holds one thread for its module only."""
    pytester.makeconftest(CONFTEST.read_text())
    start = torch.get_num_threads()
    pytester.makepyfile(test_a=f"""
import pytest, torch
def test_1_sets_the_count():
    torch.set_num_threads({start + 1})
def test_2_sees_it_put_back():
    assert torch.get_num_threads() == {start}
""", test_b="""
import pytest, torch
pytestmark = pytest.mark.usefixtures('torch_single_thread')
def test_one_thread_here():
    assert torch.get_num_threads() == 1
""", test_c=f"""
import torch
def test_and_back_after_that_module():
    assert torch.get_num_threads() == {start}
""")
    result = pytester.runpytest_inprocess('-p', 'no:cacheprovider', '-o', 'addopts=')
    result.assert_outcomes(passed=4)
    assert torch.get_num_threads() == start
