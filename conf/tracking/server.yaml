# A shared MLflow tracking server: tracking=server tracking.uri=http://host:5000 (artifacts: the server's).
defaults:
  - local
  - _self_
uri: ???
