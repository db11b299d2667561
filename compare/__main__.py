from compare.cli import main, process_start

raise SystemExit(main(started=process_start()))
