"""``graindamp report``: figures, camera, summary pages from existing outputs."""
