# Quick settings for tests and CI: smaller images, fewer features.
ingest:
  max_image_size: 1024
features:
  max_num_features: 4096
undistort:
  max_image_size: 1024
