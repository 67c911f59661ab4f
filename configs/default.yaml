# handrig default configuration: the built-in defaults, written out. Every key is optional.
# Use: handrig run-pipeline PHOTOS -w WS -c configs/default.yaml [--set section.key=value]
ingest:
  max_image_size: 1600      # longest side of the ingested images, px
  min_images: 8             # fewer usable photos is an error
features:
  max_num_features: 8192    # SIFT features per image
  peak_threshold: 0.004     # lower than COLMAP's 0.0067: skin has little contrast
matching:
  method: auto              # exhaustive up to exhaustive_max_images, else sequential
  exhaustive_max_images: 150
  guided_matching: true
sfm:
  mapper: incremental       # colmap mapper (handrig's global mapper is a later issue)
  min_registered_fraction: 0.6
undistort:
  max_image_size: 1600
