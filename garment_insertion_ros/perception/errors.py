"""Exceptions of the perception core.

The perception node catches :class:`PerceptionError` (the base of both) per frame and turns it into a
rate-limited error log / status message; nothing here logs or retries by itself.
"""


class PerceptionError(Exception):
    """Base of every error the perception core raises on purpose for a bad or unusable frame."""


class InputError(PerceptionError, ValueError):
    """The frame itself is malformed: wrong dtype or shape, colour/depth/intrinsics size mismatch,
    non-finite intrinsics, or a depth image without a single valid (finite, > 0) pixel."""


class OpeningNotFound(PerceptionError):
    """The frame is well formed but the garment opening cannot be extracted from it.

    ``reason`` is a short machine-readable tag (``no_garment_pixels``, ``no_contour``,
    ``several_contours``, ``several_holes``, ``too_few_points``, ``discontinuous``),
    ``detail`` says more for the log.
    """

    def __init__(self, reason, detail=''):
        self.reason = reason
        self.detail = detail
        super().__init__(f'{reason}: {detail}' if detail else reason)


class BodyNotFound(PerceptionError):
    """No body pixels in the configured depth range (or too few to build a cloud)."""


class BodyViewConflict(PerceptionError):
    """A camera beside the body sees through the body surface the scene camera measured (``share`` of its
    points): that camera's pose or moment is not the one given. ``index`` is its place in the side frames;
    the capture without it is still possible."""

    def __init__(self, index, share):
        self.index = index
        self.share = share
        super().__init__(f'side camera {index} sees through {100 * share:.1f} % of the body surface the scene '
                         'camera measured: its pose or its moment does not match')
