# Slow, thorough settings for a final scan: full-size images and more, affine-covariant features.
ingest:
  max_image_size: 3200
features:
  max_num_features: 16384
  estimate_affine_shape: true
undistort:
  max_image_size: 2400
