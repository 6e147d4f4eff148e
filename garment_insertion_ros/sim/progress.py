"""A dependency-free progress bar on stderr: tuples done, rate, ETA, rejected blow-ups.

On a terminal it redraws one line; in a log file (nohup) it prints a line at most every ``log_every`` s.
"""
import sys
import time


def _clock(seconds):
    seconds = int(max(0, seconds))
    return f'{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}'


class Progress:
    def __init__(self, total, done=0, stream=None, log_every=30.0, label='tuples'):
        self.total = total
        self.done = done
        self.start_done = done
        self.rejected = 0
        self.rollouts = 0
        self.label = label
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, 'isatty') and self.stream.isatty()
        self.log_every = log_every
        self.started = time.monotonic()
        self._last_print = 0.0
        self._drawn_done = None       # `done` at the last draw: finish() does not repeat the same line

    def update(self, tuples, blowup=False):
        self.done += tuples
        self.rollouts += 1
        self.rejected += int(bool(blowup))
        now = time.monotonic()
        if self.tty or now - self._last_print >= self.log_every or self.done >= self.total:
            self._last_print = now
            self.draw()

    def line(self):
        elapsed = time.monotonic() - self.started
        rate = (self.done - self.start_done) / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float('inf')
        width = 24
        filled = int(width * min(1.0, self.done / max(1, self.total)))
        rejected = 100.0 * self.rejected / max(1, self.rollouts)
        return (f'[{"#" * filled}{"." * (width - filled)}] {self.done}/{self.total} {self.label} '
                f'{rate:.2f}/s ({rate * 3600:.0f}/h) ETA {_clock(eta) if eta != float("inf") else "?"} '
                f'elapsed {_clock(elapsed)} rejected blow-ups {self.rejected} ({rejected:.2f}% of rollouts)')

    def draw(self):
        self._drawn_done = self.done
        if self.tty:
            self.stream.write('\r' + self.line())
        else:
            self.stream.write(self.line() + '\n')
        self.stream.flush()

    def finish(self):
        if self._drawn_done != self.done:
            self.draw()
        if self.tty:
            self.stream.write('\n')
        self.stream.flush()
