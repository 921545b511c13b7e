"""The paper's preprocessing (3.1), for real and synthetic products alike: both images
resampled to a common ground spacing and cropped (:mod:`.resample`), by row strips
(:mod:`.strips`), the SAR speckle-filtered (non-local means on the log amplitude)."""
