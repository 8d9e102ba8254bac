# expect: truncated_checkpoint.h5': HDF5 cannot open it, the file is truncated or damaged
# args: run --restart {dir}/truncated_checkpoint.h5
# A checkpoint cut short (a copy interrupted, a full disk): refused with the file named.
