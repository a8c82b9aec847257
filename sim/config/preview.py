"""The ``preview`` section: the look-ahead road sensor (docs/preview.md)."""

from dataclasses import dataclass

from sim.config.schema import checked, non_negative, one_of
from sim.errors import ConfigError

PREVIEW_REAR_SOURCES = ("own", "wheelbase", "both")  # a bus's rear wheels: own sensor, the front's record, both


@dataclass(frozen=True)
class PreviewConfig:
    """The look-ahead road sensor (``sim.suite.preview``); ``range_m`` 0 is no sensor (the default).

    It scans the road ahead of each wheel on its own track, ``range_m`` m, one sample per control
    period of travel; the scan reaches the controller ``delay_s`` late, each sample with Gaussian
    noise of ``noise_std_m``, and a period's scan is lost with probability ``dropout`` (the last
    one is held). ``rear``: a bus's rear wheels scan with a sensor of their own, or get the front
    wheel's scans of their track, taken wheelbase / speed earlier (wheelbase preview), or both, fused.
    """

    range_m: float = checked(non_negative)
    delay_s: float = checked(non_negative)
    noise_std_m: float = checked(non_negative)
    dropout: float = checked(lambda v: None if 0 <= v <= 1 else "must be a probability in [0, 1]")
    rear: str = checked(one_of(PREVIEW_REAR_SOURCES))


def check_preview(config: "Config", source: str) -> None:
    """The sensor's delay is a whole number of control periods (the scans come once a period)."""
    delay, period = config.preview.delay_s, config.simulation.control_period_s
    periods = delay / period
    if abs(periods - round(periods)) > 1e-9 * max(periods, 1.0):
        raise ConfigError(f"{source}: preview.delay_s: {delay!r} must be a whole multiple of "
                          f"simulation.control_period_s ({period!r}): a scan arrives once a period")
