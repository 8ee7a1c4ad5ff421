"""Passive plate-LSD fitting to optimal torque-bias histories (thesis Sec 5.7.1, 7.3)."""

from lsd_ocp.fit.extract import Cloud, cloud_from_result_file, extract_cloud
from lsd_ocp.fit.plate_fit import PlateFit, fit_plate, metrics, predict, speed_trend

__all__ = ["Cloud", "PlateFit", "cloud_from_result_file", "extract_cloud", "fit_plate",
           "metrics", "predict", "speed_trend"]
