"""Automatic SAR-optical tie points: SAR corners (:mod:`.corners`), their height hypotheses,
template matching by census with plane masks (:mod:`.similarity`, :mod:`.plane_masks`),
image windows (:mod:`.windows`) and the search itself (:mod:`.match`)."""
