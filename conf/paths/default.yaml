# Every file location of a run. Relative to the repository root (found from the package, or
# $MALTESE_ROOT), never to the working directory.
root: ${maltese_root:}
data_dir: ${.root}/data          # campaign datasets, cached under <data_dir>/<key>/<dataset>.h5
output_dir: ${.root}/outputs     # Hydra run and sweep directories (logs, .hydra/)
mlruns_dir: ${.root}/mlruns      # default MLflow store: mlflow.db + artifacts/
