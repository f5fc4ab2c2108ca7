"""A small progress bar on stderr: shown only on a terminal, silent with ``quiet``."""

import sys
import time


class Progress:
    """Report progress of ``total`` units of work; use as a context manager."""

    def __init__(self, total, label='', quiet=False, stream=None, min_interval_s=0.2):
        self.total = max(float(total), 1e-12)
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = not quiet and getattr(self.stream, 'isatty', lambda: False)()
        self.min_interval_s = min_interval_s
        self.done = 0.0
        self._started = time.monotonic()
        self._last = 0.0

    def update(self, amount):
        """Add ``amount`` units of work done and redraw at most every ``min_interval_s``."""
        self.done = min(self.total, self.done + amount)
        now = time.monotonic()
        if self.enabled and (now - self._last >= self.min_interval_s or self.done >= self.total):
            self._last = now
            fraction = self.done / self.total
            elapsed = now - self._started
            eta = elapsed * (1.0 - fraction) / fraction if fraction > 0 else 0.0
            bar = '#' * int(30 * fraction)
            self.stream.write(f'\r{self.label} [{bar:<30s}] {100 * fraction:5.1f}% '
                              f'eta {eta:5.1f} s')
            self.stream.flush()

    def __enter__(self):
        """Start the bar."""
        return self

    def __exit__(self, *exc):
        """End the bar's line."""
        if self.enabled:
            self.stream.write('\n')
            self.stream.flush()
        return False
