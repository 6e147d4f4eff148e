"""Worker processes that predict parts of one batch of candidates in parallel (no rclpy here).

Why processes and not threads: the dynamics_node once split a request over threads. Alone on the machine
that halved the time (128 candidates: 19 ms against 29 ms), but in the pipeline, with the simulator and
perception on the same two cores, the executor thread's part took 26 ms of wall time for 13 ms of CPU:
whenever the thread holding the GIL is preempted by another process, the other thread stalls after its
current torch op. Separate processes share no GIL, so a preempted worker delays only its own part.

Each worker has its own Predictor (one torch thread) built from the same checkpoint, one per opening
scale, and answers ('predict', scale, opening, body, grippers, targets) with the predicted openings. A
worker that dies, errs or does not answer in time raises WorkerError in the caller, which should then
compute that part itself and stop using the pool (close it): a late answer would otherwise be read as
the reply to the next request.
"""
import ctypes
import multiprocessing
import signal

import numpy as np

_PR_SET_PDEATHSIG = 1


class WorkerError(RuntimeError):
    """A worker process failed, died or timed out."""


def _reply(connection, message):
    """Send ``message`` to the node; False when the node has gone (it was stopped while this worker loaded or
    computed: nothing is waiting for the answer, and this worker ends quietly)."""
    try:
        connection.send(message)
    except (BrokenPipeError, ConnectionResetError):
        return False
    return True


def _serve(connection, checkpoint, native=None):
    """Worker main loop: load, say 'ready', then answer requests until None or the pipe closes."""
    try:  # die with the node that started us, whatever kills it (Linux parent-death signal)
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass
    # Ctrl-C reaches the whole process group: the node shuts its workers down itself (close), so a worker
    # ignores SIGINT rather than dying mid-request with a traceback in the node's log
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import torch

    from garment_insertion_ros.dynamics.predictor import Predictor
    torch.set_num_threads(1)
    try:
        base = Predictor.from_checkpoint(checkpoint, native=native)
    except Exception as exc:  # reported to the parent, which then runs without this worker
        _reply(connection, ('error', f'{type(exc).__name__}: {exc}'))
        return
    predictors = {1.0: base}
    if not _reply(connection, ('ready', base.model_name)):
        return
    while True:
        try:
            message = connection.recv()
        except EOFError:
            return
        if message is None:
            return
        _, scale, opening, body, grippers, targets = message
        try:
            if scale not in predictors:
                predictors[scale] = base.with_scale(scale)
            reply = ('ok', predictors[scale].predict(opening, body, grippers, targets))
        except Exception as exc:
            reply = ('error', f'{type(exc).__name__}: {exc}')
        if not _reply(connection, reply):
            return


class PredictorProcesses:
    """``n_workers`` worker processes, each with a Predictor of ``checkpoint`` (``native``: see Predictor)."""

    def __init__(self, checkpoint, n_workers, start_timeout_s=120.0, native=None):
        context = multiprocessing.get_context('spawn')  # never fork a process that runs DDS threads
        self._workers = []
        try:
            for _ in range(n_workers):
                parent_end, child_end = context.Pipe()
                process = context.Process(target=_serve, args=(child_end, str(checkpoint), native), daemon=True,
                                          name='dynamics-worker')
                process.start()
                child_end.close()
                self._workers.append((process, parent_end))
            for index in range(n_workers):
                kind, detail = self._receive(index, start_timeout_s)
                if kind != 'ready':
                    raise WorkerError(f'dynamics worker {index} did not start: {detail}')
        except BaseException:
            self.close()
            raise

    def __len__(self):
        return len(self._workers)

    def submit(self, index, scale, opening, body, grippers, targets):
        """Send one part to worker ``index``; collect it with ``result(index)``."""
        process, connection = self._workers[index]
        try:
            connection.send(('predict', float(scale), np.asarray(opening), np.asarray(body),
                             np.asarray(grippers), np.asarray(targets)))
        except (OSError, ValueError) as exc:
            raise WorkerError(f'dynamics worker {index} is gone: {exc}') from exc

    def result(self, index, timeout_s):
        kind, detail = self._receive(index, timeout_s)
        if kind != 'ok':
            raise WorkerError(f'dynamics worker {index}: {detail}')
        return detail

    def _receive(self, index, timeout_s):
        process, connection = self._workers[index]
        try:
            if not connection.poll(timeout_s):
                raise WorkerError(f'dynamics worker {index} did not answer within {timeout_s:g} s'
                                  + ('' if process.is_alive() else f' (exited with {process.exitcode})'))
            return connection.recv()
        except (EOFError, OSError) as exc:
            raise WorkerError(f'dynamics worker {index} died (exit code {process.exitcode})') from exc

    def close(self):
        for process, connection in self._workers:
            try:
                connection.send(None)
            except (OSError, ValueError):
                pass
            connection.close()
        for process, _ in self._workers:
            process.join(timeout=2.0)
            if process.is_alive():
                process.kill()
                process.join(timeout=2.0)
        self._workers = []
