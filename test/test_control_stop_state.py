"""The planner's side of a stop: nothing planned before an e-stop or a restart goes out, the halt repeats until
the robot confirms it, and a restart is refused while the e-stop topic still says true."""
import threading

from garment_insertion_ros.control.stop_state import PlannerStops


def test_a_target_planned_before_a_stop_or_a_restart_is_not_published():
    stops = PlannerStops()
    _, episode = stops.begin_cycle()
    with stops.publishing(episode) as allowed:
        assert allowed
    assert stops.estop('test')
    assert not stops.estop('again'), 'only the first of a run of stops is logged'
    with stops.publishing(episode) as allowed:
        assert not allowed, 'planned before the e-stop'
    assert stops.restart() == (True, 'restarted')
    with stops.publishing(episode) as allowed:
        assert not allowed, 'planned before the restart'
    restart, episode = stops.begin_cycle()
    assert restart and stops.begin_cycle()[0] is False, 'the restart is started once, by the next cycle'
    with stops.publishing(episode) as allowed:
        assert allowed


def test_a_stop_waits_for_a_publication_in_progress_and_wins_after_it():
    stops = PlannerStops()
    _, episode = stops.begin_cycle()
    stopped = threading.Event()
    with stops.publishing(episode) as allowed:
        assert allowed
        stopper = threading.Thread(target=lambda: (stops.estop('during publication'), stopped.set()))
        stopper.start()
        assert not stopped.wait(0.2), 'the stop must not interleave with a publication'
    stopper.join(5)
    assert stopped.is_set() and stops.estopped
    with stops.publishing(episode) as allowed:
        assert not allowed


def test_the_halt_repeats_until_the_robot_says_halted_at_rest():
    stops = PlannerStops()
    assert not stops.halt_needed(None), 'nothing to repeat before a stop'
    stops.estop('test')
    assert stops.halt_needed(None) and stops.halt_needed({'halted': False, 'phase': 'moving'})
    assert stops.halt_needed({'halted': True, 'phase': 'moving'}), 'halted but still moving'
    assert not stops.halt_needed({'halted': True, 'phase': 'settling'})
    assert not stops.halt_needed(None), 'confirmed: no more halts until the next stop'


def test_restart_is_refused_while_the_estop_topic_is_true():
    stops = PlannerStops()
    stops.asserted = True
    stops.estop('e-stop asserted on emergency_stop')
    accepted, message = stops.restart()
    assert not accepted and 'still True' in message and stops.estopped
    stops.asserted = False
    assert stops.restart()[0] and not stops.estopped
