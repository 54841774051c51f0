from burrowlab.cli import main

main()
