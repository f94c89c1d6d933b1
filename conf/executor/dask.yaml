# dask.distributed through joblib. With no address, a local cluster of n_jobs single-threaded
# worker processes is started; with an address (tcp://scheduler:8786), that cluster is used.
kind: dask
n_jobs: 2
address: null
