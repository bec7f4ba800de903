# dope_pose with the DOPE-contract networks trained on the generator's objects
# (models/README.md; `manigraph vision train-dope`). Trained at 256x192: frames are resized
# to that height. The objects of the pushing, put-on-top and take-down demonstrations (small
# box, cup, big box) have networks; the other catalogue objects do not yet (docs/results.md).
ros:
  health_period_s: 5
dope:
  input_height: 192
  models:
    - class_name: small_box
      network: models/dope-small_box/model.onnx
      dimensions_cm: [7.0, 7.0, 6.0]
    - class_name: cup
      network: models/dope-cup/model.onnx
      dimensions_cm: [9.0, 9.0, 8.0]
    - class_name: big_box
      network: models/dope-big_box/model.onnx
      dimensions_cm: [11.0, 11.0, 6.0]
