"""cranecat.hmi: the seed's TwinCAT HMI as a web page served by the loop's process.

server.py (aiohttp in its own thread; latest-snapshot handoff), commands.py (the switches'
bounded queue the loop drains), snapshot.py (what the page shows, built off the loop
thread), station.py (CLI options; recorder + page as the loop's hooks), static/ (page).
"""
