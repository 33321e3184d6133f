# pakt-eval +task=ram checkpoint=PATH trials=100
# The controller is the one the checkpoint was trained with.
checkpoint: ???
trials: 100
seed: 123456
video: false            # save an mp4 of the first trial (needs .[examples])
out: null               # default: <run dir>/eval.json
