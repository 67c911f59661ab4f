# Quick settings for tests and CI: smaller images.
ingest:
  max_image_size: 1024
undistort:
  max_image_size: 1024
