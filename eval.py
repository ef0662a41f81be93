"""eval.py -- the command lives in interrep_mjx/cli/evaluate.py; `python eval.py --help` lists its flags."""

from interrep_mjx.cli.evaluate import main

if __name__ == "__main__":
    main()
