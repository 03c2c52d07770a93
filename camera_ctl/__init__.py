"""Camera control service: image statistics and (with later work) the PI self-calibration.

Statistics (``camera_ctl.stats``) are what the controllers measure on each frame: the luma
histogram, the thesis's 5-region Mean Sample Value, and mean U and V over a white reference.
"""

from camera_ctl.stats import FrameStatistics, luma_histogram, mean_sample_value, measure

__all__ = ["FrameStatistics", "luma_histogram", "mean_sample_value", "measure"]
