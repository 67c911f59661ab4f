# handrig default configuration: the built-in defaults, written out. Every key is optional.
# Use: handrig run-pipeline PHOTOS -w WS -c configs/default.yaml [--set section.key=value]
ingest:
  max_image_size: 1600      # longest side of the ingested images, px
  min_images: 8             # fewer usable photos is an error
features:
  max_num_features: 4096    # SIFT features per image; matching time grows with its square
  peak_threshold: 0.004     # lower than COLMAP's 0.0067: skin has little contrast
  first_octave: 0           # -1 upsamples first: more tiny features, 4x the pixels
matching:
  method: auto              # exhaustive up to exhaustive_max_images, else sequential
  exhaustive_max_images: 60  # exhaustive costs N²/2 pairs: 1770 at 60 views
  guided_matching: false    # true: COLMAP's matcher, ~2x inliers, ~3x time, not reproducible
sfm:
  mapper: global            # handrig's (issue 9; falls back to colmap mapper); incremental: colmap mapper
  min_registered_fraction: 0.6
  fix_intrinsics_while_mapping: true   # EXIF focal fixed while mapping, refined at the end
undistort:
  max_image_size: 1600
mvs:
  max_image_size: 1600      # longest side processed, px
  num_source_views: 5       # source views per reference view
  num_best_views: 2         # multi-view cost over the best K sources
  roi: hand                 # only around the 2D hand keypoints (full: the whole image)
mesh:
  tube_prior: true          # fingers as fitted tubes bound the unseen space under them (see mesh.h)
  tube_margin_mm: 1.5       # the tube prior carves beyond the fitted radius plus this
  tube_cleft_width_mm: 1.5  # ... and a cleft this wide between fingers closer than two margins
  palm_prior: true          # the unseen palm is no thicker than a bound (see mesh.h)
  palm_max_thickness: 0.65  # ... that bound over the index-pinky MCP span (adults ~0.5)
  palm_thickness: 0.5       # photographed from above: the unseen underside's estimate, likewise
texture:
  atlas_size: 4096          # largest atlas side, texels (smaller when the hand needs fewer)
  level_seams: false        # global colour levelling: on when photos differ in exposure
