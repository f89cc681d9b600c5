# Parameters of the perception node (src/dual_arm_htn/perception). Loaded with <rosparam> into the
# node's private namespace by launch/inc/perception.launch.xml; every key is checked at start-up.
# Units: metres, seconds, degrees where the name says so; HSV in OpenCV's ranges (H 0-180, S/V 0-255).

# HSV ranges per colour of config/puzzle.yaml: a list of [[h_lo, s_lo, v_lo], [h_hi, s_hi, v_hi]]
# boxes (red wraps around hue 0, so it has two). Calibrated on the simulated Kinect images: the hues
# of the pieces are green ~65, red ~1, blue ~114, yellow ~26; the catcher's orange sphere (~15) and
# the wooden table (~15, S ~120) must fall outside every box, hence the yellow box starting at 21 and
# red ending at 8, and the high saturation floor.
hsv_ranges:
  green:  [[[50, 140, 50], [80, 255, 255]]]
  red:    [[[0, 150, 50], [7, 255, 255]], [[172, 150, 50], [180, 255, 255]]]
  blue:   [[[100, 140, 50], [125, 255, 255]]]
  yellow: [[[21, 140, 50], [34, 255, 255]]]

# Morphological opening of each colour mask (pixels; 0 = none). Removes isolated noisy pixels that
# fall in a colour box; kept at 0 or 1 because a table-view piece is only ~20 pixels wide.
open_kernel_px: 0

# A blob's footprint area must lie within [min_area_ratio * smallest, max_area_ratio * largest]
# footprint area of its colour (world m^2, from the pixel count and the depth).
min_area_ratio: 0.35
max_area_ratio: 2.5
# A table-view face that cannot be one piece is taken for pieces that touch (the depth image shows
# no gap to split them at): its Blob has `merged` set (its centre may be a gap). It cannot be one
# piece when larger than merged_area_ratio * the largest footprint area of its colour (one face
# measures at most ~1.12 times its footprint on 70 cluttered layouts), or when its outline's best
# XOR score is below merged_min_score (one piece: 0.58 at worst there; two touching: ~0.3).
merged_area_ratio: 1.25
merged_min_score: 0.45

# Table view: blobs whose top face is not within this band above the table top are ignored (a piece
# held by the picker, the sphere); metres above config/world.yaml table.top_z.
table_face_min_dz: 0.01
table_face_max_dz: 0.08

# Pixels of a blob deeper than its top face by more than this are the prism's side walls, seen in
# perspective off the optical axis: left out of the face mask used for shape and position (m).
side_depth_tol: 0.012

# XOR alignment: coarse and fine rotation steps (degrees).
coarse_step_deg: 12.0
fine_step_deg: 1.0

# Yaw from the depth image (perception/orientation.py): the footprint's top face (and the upper
# side_depth_tol of its walls, seen in perspective) rendered as pixel coverage and fitted to the
# blob's face in the sharp depth image, which keeps the corners that the colour image's blur rounds
# off (the XOR search above still gives S). A grid of yaw_coarse_step_deg over the symmetry period,
# then three yaws yaw_fine_step_deg apart around its best and their parabola (degrees).
yaw_coarse_step_deg: 20.0
yaw_fine_step_deg: 4.0
# The yaw's standard error (Blob.msg yaw_std): the misfit's curvature at the minimum, times
# yaw_std_scale (the curvature's formula takes the pixels' residuals as independent; along an edge
# they are not: 1.75 makes twice the std cover 95 % of the table view's errors, make
# bench-perception yaw_error_deg.within_2std), mixed with a uniform law over the period for the
# weight of the other yaws whose misfit comes within a few yaw_misfit_scale of the best (squared
# coverage residual, pixels): a round or worn outline that fits almost as well elsewhere.
yaw_std_scale: 1.75
yaw_misfit_scale: 2.0

# Like with like: the footprint template is rasterised at the blob's scale and then blurred and
# thresholded as the camera's colour image is before segmentation. template_blur_px is the sensor
# model's nominal blur (px, the Kinect colour stream's softness; config/sim.yaml camera_noise
# blur_sigma models the same sensor); the threshold (coverage fraction at which a blurred edge pixel
# enters the colour mask) is estimated per blob from the image (its interior and surrounding colours
# run through the HSV boxes); default_coverage_threshold is used when that estimate is impossible.
template_blur_px: 3.8
# Gaussian smoothing (px) of the colour image before segmentation: it averages the pixel noise
# away so that blob outlines are not ragged; the templates are blurred by the combined blur.
denoise_blur_px: 1.5
default_coverage_threshold: 0.5

# S from the XOR score x = 1 - |A xor B| / |A or B|, a likelihood of the footprint given the blob:
# s = exp(-max(0, similarity_reference_score - x) / T) with T = similarity_temperature *
# similarity_reference_px / D, D the blob's equivalent diameter (px); similarity_temperature 0 = use
# x itself. similarity_reference_score: what a correct match scores on these images (~0.92-0.96
# from the ceiling and at the close look; the cross's thin arms ~0.88), so a correct match has S
# near 1 at both distances. The temperature is the score deficit per factor e for a blob of the
# reference size (the ceiling's ~20 px); it shrinks as 1/D because the overlap lost to a pixel of
# outline noise is ~perimeter/area: from the ceiling, octagram and hexagon differ by 0-2 points
# (ambiguous), the triangle by ~30 (certain); at the close look (~65 px) 5 points are decisive.
similarity_temperature: 0.04
similarity_reference_px: 20.0
similarity_reference_score: 0.92
# T shrinks as (similarity_reference_px / D) ** similarity_size_exponent. 1.5 rather than 1: the
# evidence of the close look must survive the scaling. When the only other blob of a colour is
# ambiguous (its row [1, 1]), Sinkhorn gives the examined blob the odds sqrt(1 / s_wrong): with
# exponent 1 a clear close look (s_wrong ~0.03) left P ~0.85 / 0.15, entropy 0.62, and the
# examination failed although the view was unambiguous; with 1.5 (s_wrong ~0.002) P ~0.96.
similarity_size_exponent: 1.5

# Smallest in-colour similarity (keeps every colour block of S fully positive: total support).
similarity_floor: 0.001

# Sinkhorn-Knopp: tolerance on row and column sums, and the iteration bound.
sinkhorn_tol: 1.0e-9
sinkhorn_max_iter: 20000

# Blob ids are kept between observations by nearest position within this distance (m).
track_gate: 0.12

# Close look: the held piece is the largest blob of the expected colour whose centroid is within
# this distance (m, in the close-look plane) of the close-look point's image, and whose area is at
# least min_area_ratio of the colour's smallest footprint at that depth.
close_look_radius: 0.08

# Node: how long a service waits for an image at least as new as the request (s, sim time is what
# is compared, the wait is wall time), and for TF (s).
image_timeout: 5.0
tf_timeout: 1.0
# Use TF for the camera pose (world -> kinect_rgb_optical_frame); false: config/world.yaml.
use_tf: true
