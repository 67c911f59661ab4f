# Quick settings for tests and CI: smaller images.
ingest:
  max_image_size: 1024
undistort:
  max_image_size: 1024
mvs:
  max_image_size: 400       # a quarter of the pixels of 800: enough to test the stage end to end
  num_source_views: 5
  num_best_views: 2
  roi: hand                 # only around the 2D hand keypoints
