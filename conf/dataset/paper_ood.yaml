# paper + test-data-2 (fuel flow +20 %, rpm -17 %: outside the training range) as a third test set.
defaults:
  - paper
  - _self_
test:
  test_2: test-data-2
