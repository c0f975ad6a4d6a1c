"""From tracked X-ray points to the salamander's median swimming kinematics (thesis 2.1-2.2):
importers, calibration, segmentation, signals, statistics across trials."""
