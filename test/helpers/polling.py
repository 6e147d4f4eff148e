"""Wait for conditions by polling: on a loaded machine fixed sleeps are either too short or too slow."""
import time


def wait_until(predicate, timeout_s, interval_s=0.05, message='condition'):
    """Call ``predicate`` until it returns something truthy (returned); AssertionError after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while True:
        result = predicate()
        if result:
            return result
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout_s} s waiting for {message}')
        time.sleep(interval_s)
