"""``make paper`` pieces: argument errors, the missing-case count, and the results document."""

import pandas as pd
import pytest


from experiments import paper, report  # noqa: E402


@pytest.mark.parametrize(("args", "message"), [(["--models", "foo"], "--models: unknown ['foo']"),
                                                (["--studies", "bar"], "--studies: unknown ['bar']")])
def test_bad_arguments_name_the_value_and_the_choices(args, message, capsys):
    with pytest.raises(SystemExit) as err:
        paper.main(args)
    assert err.value.code == 2
    assert message in capsys.readouterr().err


def test_missing_cases_of_an_empty_data_dir_are_every_dataset(tmp_path):
    assert paper._missing_cases(tmp_path) == sum(paper.CASES.values()) == 140  # test-data-1c: 64 of them


def test_results_document_on_an_empty_store_says_so(tmp_path):
    text = report.results_markdown(f"sqlite:///{tmp_path}/mlflow.db")
    for study in ("compare_methods", "training_size", "transfer_learning"):
        assert f"No `{study}` runs in this store yet." in text


def test_smallest_size_within_one_percent():
    by_size = pd.DataFrame({"no_ppm": [5.0, 0.9, 0.8], "torque_nm": [0.5, 1.2, 0.7]},
                           index=pd.Index([1500, 3000, 6000], name="n_points"))
    assert report.smallest_size_within(by_size) == 6000
    assert report.smallest_size_within(by_size, 0.1) is None


def test_failed_jobs_the_tables_do_not_show_are_named_with_their_error(tmp_path):
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    client = MlflowClient(uri)
    exp = client.create_experiment("compare_methods", artifact_location=str(tmp_path / "artifacts"))
    for model, status, error in (("dnn", "FAILED", "an earlier failure"), ("dnn", "FINISHED", None),
                                 ("etr", "FAILED", "killed: out of memory")):
        run = client.create_run(exp, tags={"maltese.model": model, **({"error": error} if error else {})})
        client.set_terminated(run.info.run_id, status=status)
    (line, blank) = report._failed_lines("compare_methods", uri, shown={"dnn"})
    assert line.startswith("Failed jobs, not in the tables: etr (run ") and "killed: out of memory" in line
    assert "dnn" not in line and blank == ""
    assert report._failed_lines("compare_methods", uri, shown={"dnn", "etr"}) == []
    assert report._failed_lines("no_such_study", uri, shown=set()) == []
