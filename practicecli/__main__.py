from practicecli.cli import main

main()
